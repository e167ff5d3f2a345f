"""A process that dies half-way through a registration or a champion move leaves the registry
consistent: no half-registered version, no second version when the registration is done again,
and ``champion`` where it was until a move completes (docs/faults.md).

The death is an exception no code of ours catches (`_Died`, a `BaseException`), raised from
the real MLflow client at the chosen request, on a real SQLite store: the store holds what the
requests before it wrote and nothing after, as after a SIGKILL at that point. (Unlike a
SIGKILL, ``finally`` blocks run: the champion's lock is released on the way out, where a killed
process's file lock is released by the kernel and a server lock by its lease running out,
tests/tasks/test_locks.py.) The last test kills a champion move for real, with SIGKILL."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from mlflow import MlflowClient

from schemas.presets import build_config
from tasks import registry, tracking
from tasks.champion import move_champion
from tests.tasks.policies import HOPPER_OBS, constant_td3

NAME = "gcurriculum-hopper-gc"


class _Died(BaseException):
    """The process ends here: nothing after this request runs."""


def _dies_at(
    monkeypatch: pytest.MonkeyPatch, method: str, call: int = 1, after: bool = False
) -> list[int]:
    """The ``call``-th request of ``MlflowClient.<method>`` ends the process, before it is
    sent or (``after``) once the store has answered it; how many calls were made so far."""
    original: Callable[..., Any] = getattr(MlflowClient, method)
    calls = [0]

    def dying(self: MlflowClient, *args: Any, **kwargs: Any) -> Any:
        calls[0] += 1
        if calls[0] != call:
            return original(self, *args, **kwargs)
        if after:
            original(self, *args, **kwargs)
        raise _Died(method)

    monkeypatch.setattr(MlflowClient, method, dying)
    return calls


def _register(run_id: str, policy: Path, config) -> str:
    return registry.log_policy_model(
        run_id, policy, config, HOPPER_OBS, epoch=0, results={"x": 0.5}
    )


def _versions() -> list[tuple[str, dict[str, str]]]:
    found = MlflowClient(tracking.tracking_uri()).search_model_versions(f"name = '{NAME}'")
    return sorted((v.version, dict(v.tags)) for v in found)


def test_a_registration_cut_short_is_done_once_when_retried(mlflow_store: Path) -> None:
    config = build_config("hopper", "smoke", method="gc", overrides={"agent.backend": "sb3"})
    run_id, policy = constant_td3(0.0, mlflow_store / "run", config)
    # died after the model's files were logged, before the version was made: no version
    with pytest.MonkeyPatch.context() as patch, pytest.raises(_Died):
        _dies_at(patch, "create_model_version")
        _register(run_id, policy, config)
    assert _versions() == []
    # died once the store made the version, before the caller heard of it: the retry (a
    # task's, or `gcurriculum resume`'s) finds it and makes no second one
    with pytest.MonkeyPatch.context() as patch, pytest.raises(_Died):
        _dies_at(patch, "create_model_version", after=True)
        _register(run_id, policy, config)
    ((version, tags),) = _versions()
    assert _register(run_id, policy, config) == f"models:/{NAME}/{version}"
    assert [v for v, _ in _versions()] == [version]  # still one
    assert tags["epoch"] == "0" and tags["x"] == "0.5" and tags["seed"] == str(config.seed)


def test_a_champion_move_cut_short_leaves_the_champion_where_it_was(mlflow_store: Path) -> None:
    config = build_config("hopper", "smoke", method="gc", overrides={"agent.backend": "sb3"})
    first = _register(*constant_td3(0.0, mlflow_store / "a", config), config).rsplit("/", 1)[1]
    second = _register(*constant_td3(0.0, mlflow_store / "b", config), config).rsplit("/", 1)[1]
    assert move_champion(NAME, first, None)
    # died between the two aliases: previous-champion was set, champion not yet
    with pytest.MonkeyPatch.context() as patch, pytest.raises(_Died):
        calls = _dies_at(patch, "set_registered_model_alias", call=2)
        move_champion(NAME, second, first)
    assert calls == [2]
    assert registry.alias_version(NAME, registry.CHAMPION).version == first
    assert registry.alias_version(NAME, registry.PREVIOUS).version == first
    # the move made again (its lock free) completes; one that expects the old state is refused
    assert move_champion(NAME, second, first)
    assert registry.alias_version(NAME, registry.CHAMPION).version == second
    assert registry.alias_version(NAME, registry.PREVIOUS).version == first
    assert not move_champion(NAME, first, first)
    assert registry.alias_version(NAME, registry.CHAMPION).version == second


KILLED_BETWEEN_ALIASES = """
import os, signal, sys
from mlflow import MlflowClient
from tasks.champion import move_champion
original = MlflowClient.set_registered_model_alias
def then_killed(self, *args, **kwargs):
    original(self, *args, **kwargs)
    os.kill(os.getpid(), signal.SIGKILL)  # the store has the first alias, nothing after it
MlflowClient.set_registered_model_alias = then_killed
move_champion(sys.argv[1], sys.argv[2], sys.argv[3])
"""


def test_a_champion_move_sigkilled_between_its_aliases_frees_its_lock_at_once(
    mlflow_store: Path,
) -> None:
    """A real SIGKILL where the move above died by an exception: a process moving the champion
    is killed once its first alias request (previous-champion) is answered. The champion is
    where it was, and the model's lock, which the kernel released with the process's file, is
    free at once: the move made again completes without waiting."""
    config = build_config("hopper", "smoke", method="gc", overrides={"agent.backend": "sb3"})
    first = _register(*constant_td3(0.0, mlflow_store / "a", config), config).rsplit("/", 1)[1]
    second = _register(*constant_td3(0.0, mlflow_store / "b", config), config).rsplit("/", 1)[1]
    assert move_champion(NAME, first, None)
    killed = subprocess.run(
        [sys.executable, "-c", KILLED_BETWEEN_ALIASES, NAME, second, first],
        env={**os.environ, "MLFLOW_TRACKING_URI": tracking.tracking_uri()},
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert killed.returncode == -signal.SIGKILL, killed.stderr[-2000:]
    assert registry.alias_version(NAME, registry.CHAMPION).version == first
    assert registry.alias_version(NAME, registry.PREVIOUS).version == first
    started = time.monotonic()
    assert move_champion(NAME, second, first)
    assert time.monotonic() - started < 10  # no wait for a lock the dead process held
    assert registry.alias_version(NAME, registry.CHAMPION).version == second
