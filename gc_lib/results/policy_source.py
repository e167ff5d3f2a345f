"""Where a policy to evaluate or replay comes from: a run directory (its selected epoch), an
epoch directory or a ``policy.zip`` — and whether it fits a benchmark.

Every problem is a `PolicySourceError` with a one-line message naming the option
(``checkpoint: ...``), for the command line to print as is.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gc_lib.benchmarks import make_env
from gc_lib.benchmarks.options import env_kwargs
from gc_lib.results.run_store import RunDirError, RunStore
from gc_lib.rl.actor_file import load_actor
from gc_lib.rl.agents import load_policy_file
from gc_lib.rl.checkpoint_files import ACTOR_FILE, POLICY_FILE
from gc_lib.rl.policies import Policy, SB3Policy, act
from gc_lib.rl.training import warm_start_source
from schemas.config import RunConfig
from schemas.results import WarmStart


class PolicySourceError(ValueError):
    """The policy cannot be loaded, or does not fit the benchmark (one-line message)."""


@dataclass(frozen=True)
class LoadedPolicy:
    policy: Policy
    benchmark: str | None
    """The benchmark the source says it was trained on (None: unknown)."""
    env_options: dict[str, Any] = field(default_factory=dict)
    """What the run's environments were made with (`gc_lib.benchmarks.options.env_kwargs`:
    its step budget, a gymnasium environment's failure spec and scenario steps); empty when
    the source does not say (the benchmark's defaults)."""

    def options(self, max_episode_steps: int | None = None) -> dict[str, Any]:
        """``env_options``, with another step budget if one is given.

        Args:
            max_episode_steps: the step budget (None: the run's, or the benchmark's).
        """
        if max_episode_steps is None:
            return dict(self.env_options)
        return {**self.env_options, "max_episode_steps": max_episode_steps}


def checkpoint_dir(path: Path) -> Path:
    """The checkpoint directory ``path`` stands for: a run directory's validation-selected
    epoch (its last without validation), else ``path`` itself. `PolicySourceError` for a run
    directory with nothing committed or an unreadable manifest.

    Args:
        path: a run directory, an epoch directory or another checkpoint directory.
    """
    store = RunStore(path)
    if not store.exists():
        return path
    try:
        manifest = store.read_manifest()
    except RunDirError as error:
        raise PolicySourceError(f"checkpoint: {error}") from None
    if not manifest.epochs:
        raise PolicySourceError(f"checkpoint: {path} has no committed epoch yet")
    return store.epoch_dir(manifest.selected_epoch)


def warm_start(config: RunConfig) -> WarmStart | None:
    """What ``config.init_from`` stands for, checked against the config before anything is
    written (`gc_lib.rl.training.warm_start_source`: backend, algorithm, layer sizes, spaces;
    and, for an epoch of a run directory, the benchmark that run trained on), as the record the
    new run keeps of its source (None: no ``init_from``). `PolicySourceError` or ValueError,
    one line naming ``init_from``.

    Args:
        config: The configuration of the run to warm-start.
    """
    if config.init_from is None:
        return None
    try:
        directory = checkpoint_dir(Path(config.init_from))
    except PolicySourceError as error:
        raise PolicySourceError(str(error).replace("checkpoint:", "init_from:", 1)) from None
    warm_start_source(config, directory)
    record = WarmStart(source=str(directory.resolve()))
    owner = RunStore.holding(directory)
    if owner is None:
        return record
    store, epoch = owner
    try:
        source = store.read_manifest()
    except RunDirError as error:
        raise PolicySourceError(f"init_from: {error}") from None
    if source.config.benchmark != config.benchmark:
        raise PolicySourceError(
            f"init_from: {config.init_from} was trained on {source.config.benchmark}; this "
            f"run trains on {config.benchmark}"
        )
    return record.model_copy(
        update={
            "mlflow_run_id": source.mlflow_run_id,
            "config_hash": source.config.config_hash(),
            "epoch": epoch,
        }
    )


def load_checkpoint(checkpoint: Path, benchmark: str | None = None) -> LoadedPolicy:
    """The policy of a run directory or of a run's record (its validation-selected epoch), of
    an epoch directory of either, or of a policy file; ``benchmark`` overrides the run's. A
    record's epoch holds its policy's actor alone (``actor.npz``, `gc_lib.rl.actor_file`),
    loaded into an agent of its run's config: it plays as the policy it was taken from.

    Args:
        checkpoint: a run directory or record, an epoch directory of either, or a ``policy.zip``.
        benchmark: the benchmark it plays (None: the run's, where the source names one).
    """
    options: dict[str, Any] = {}
    config: RunConfig | None = None
    directory: Path | None = checkpoint if checkpoint.is_dir() else None
    try:
        if directory is not None and (store := RunStore(directory)).exists():
            manifest = store.read_manifest()
            config = manifest.config
            directory = store.epoch_dir(manifest.selected_epoch if manifest.epochs else 0)
        elif directory is not None and (owner := RunStore.holding(directory)) is not None:
            config = owner[0].read_manifest().config
    except RunDirError as error:
        raise PolicySourceError(f"checkpoint: {error}") from None
    if config is not None:
        benchmark = benchmark or config.benchmark
        options = env_kwargs(config)
    if directory is not None:
        actor = directory / ACTOR_FILE
        if not (directory / POLICY_FILE).exists() and actor.exists() and config is not None:
            env = make_env(config.benchmark, **options)
            try:
                model = load_actor(config.agent, actor, env)
            except ValueError as error:
                raise PolicySourceError(f"checkpoint: {error}") from None
            return LoadedPolicy(SB3Policy(model), benchmark, options)
        checkpoint = directory / POLICY_FILE
    if not checkpoint.exists():
        raise PolicySourceError(f"checkpoint: {checkpoint} does not exist")
    try:
        model = load_policy_file(checkpoint)
    except ValueError as error:
        raise PolicySourceError(f"checkpoint: {error}") from None
    return LoadedPolicy(SB3Policy(model), benchmark, options)


def check_fits(policy: Policy, benchmark: str, source: str) -> None:
    """One action on the benchmark's first observation: a policy of another benchmark (other
    observation or action shapes) fails here, in one line, instead of deep in a rollout.

    Args:
        policy: the policy.
        benchmark: the benchmark it should play.
        source: what the error line names first (the option that gave the policy).
    """
    try:
        env = make_env(benchmark)
    except ValueError as error:
        raise PolicySourceError(str(error)) from None
    obs, _ = env.reset(seed=0)
    expected = env.action_space.shape
    env.close()
    try:
        actions = act(policy, obs[None, :].astype(np.float32))
        fits = actions.shape[1:] == expected
    except Exception:
        fits = False
    if not fits:
        raise PolicySourceError(
            f"{source}: this policy does not fit {benchmark} (observations of shape "
            f"{obs.shape}, actions of shape {expected})"
        )
