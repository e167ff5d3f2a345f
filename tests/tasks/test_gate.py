"""The gate's tasks on registered policies: both tests, on the gate's own scenarios and on
the archive."""

from __future__ import annotations

from pathlib import Path

import pytest

from gc_lib.results.run_store import RunStore
from gc_lib.rl.scenarios import gate_scenarios
from schemas.archive import ArchiveEntry, FailureArchive
from schemas.presets import build_config
from schemas.promotion import GateConfig
from tasks import registry
from tasks.promotion import evaluate_gate
from tests.tasks.policies import HOPPER_OBS, registered_constant_td3


def test_the_gate_on_registered_policies(mlflow_store: Path) -> None:
    """Standing still keeps the payload up for 150 steps; full reverse torque drops it."""
    config = build_config("hopper", "smoke", method="gc", overrides={"agent.backend": "sb3"})
    _, falls = registered_constant_td3(-1.0, mlflow_store / "falls", config)
    _, stands = registered_constant_td3(0.0, mlflow_store / "stands", config)
    name = "gcurriculum-hopper-gc"
    assert (
        registry.log_policy_model(  # idempotent: the same run and epoch, the same version
            registry.version_info(name, falls).run_id,
            RunStore(mlflow_store / "falls").policy_path(0),
            config,
            HOPPER_OBS,
            epoch=0,
        )
        == f"models:/{name}/{falls}"
    )
    champion, challenger = registry.version_info(name, falls), registry.version_info(name, stands)
    empty = FailureArchive(benchmark="hopper")
    options = {"max_episode_steps": 150}
    decision = evaluate_gate(champion, challenger, GateConfig(test_size=20), empty, 7, options)
    assert decision.promote and decision.test.paired.only_champion_fails == 20
    assert decision.test.paired.only_challenger_fails == 0 and decision.stream == 7
    assert decision.test.p_value == pytest.approx(0.5**20)
    # the fallen policy's failures as the archive: standing never regresses on them
    # and the falling policy's own test failures, which the gate leaves out
    found = gate_scenarios("hopper", 7, 8)
    archive = empty.add(
        [ArchiveEntry(scenario=g, source="x", epoch=0, kind="test") for g in found[:5]]
        + [
            ArchiveEntry(scenario=g, source=str(mlflow_store / "falls"), epoch=0, kind="test")
            for g in found[5:]
        ]
    )
    gate = GateConfig(test_size=20, archive_min_size=5)
    back = evaluate_gate(challenger, champion, gate, archive, 7, options)
    assert back.verdict == "rejected" and back.test.p_value == 1.0
    assert back.archive is not None and not back.archive.passed  # falling: a regression
    assert back.archive.paired.scenarios == 5 and back.archive_left_out == 3
    lander = registry.VersionInfo(name, "9", "r", "lunar-lander", 0, None)
    with pytest.raises(registry.RegistryError, match="was trained on lunar-lander"):
        evaluate_gate(lander, challenger, GateConfig(), empty)
