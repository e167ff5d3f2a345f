"""``train`` and ``resume``: one run, from a preset or from its run directory."""

from __future__ import annotations

# The commands import what they run inside their bodies (see gcurriculum/__init__.py): --help
# and a refused input answer before torch, JAX, Prefect's engine or MLflow load.
import os
from pathlib import Path
from typing import Annotated, Any

import typer
from pydantic import ValidationError
from rich.markup import escape

from flows.console import err, print_summary
from gc_lib.methods.registry import configure, method_ids
from gc_lib.results.run_store import RunStore
from gcurriculum.support import (
    UsageError,
    check_output_dir,
    fail,
    interruptible,
    parse_overrides,
    unreachable_servers_end_in_one_line,
)
from schemas import BENCHMARK_IDS
from schemas.config import RunConfig
from schemas.presets import PRESET_NAMES, ConfigError, format_validation_error

app = typer.Typer()


def _check_warm_start(config: RunConfig) -> None:
    """A bad ``init_from`` in one line, before Prefect starts or anything is written."""
    if config.init_from is None:
        return
    from gc_lib.results.policy_source import warm_start

    try:
        warm_start(config)
    except ValueError as error:  # PolicySourceError is one
        raise UsageError(str(error)) from None


def _check_memory(config: RunConfig) -> None:
    """A replay buffer larger than the machine's memory, in one line before any work."""
    from gc_lib.rl.training import check_memory

    try:
        check_memory(config)
    except ValueError as error:
        raise UsageError(str(error)) from None


CORES_HELP = (
    "Processes, one core each: 2 or more evaluate each epoch beside the next one's search and "
    "training (same results); default: 2 when a second core is free, else 1."
)
Cores = Annotated[int | None, typer.Option(min=1, help=CORES_HELP)]


def _run_training(config: RunConfig, run_dir: str, register: bool, cores: int | None) -> None:
    """Run the training flow; on Ctrl-C say how to continue (committed epochs are kept)."""
    from flows.genetic_curriculum import genetic_curriculum
    from gc_lib.results.run_store import RunDirBusy, RunStore
    from gc_lib.system.threads import requested_processes

    try:
        RunStore(run_dir).check_free()  # fail fast, before Prefect starts
        if cores is None:
            requested_processes()
    except RunDirBusy as error:
        raise fail(f"run_dir: {error}") from None
    except ValueError as error:
        raise fail(str(error)) from None
    kept, again = f"the committed epochs are kept in {run_dir}", f"resume {run_dir}"
    with interruptible(kept, again), unreachable_servers_end_in_one_line(kept, again):
        summary = genetic_curriculum(config, run_dir, register, cores)
    print_summary(summary)


@app.command()
def train(
    benchmark: Annotated[
        str, typer.Option(help=f"One of: {', '.join(BENCHMARK_IDS)}.")
    ] = "lunar-lander",
    method: Annotated[
        str, typer.Option(help=f"One of: {', '.join(method_ids())} (`gcurriculum methods`).")
    ] = "gc",
    preset: Annotated[str, typer.Option(help=f"One of: {', '.join(PRESET_NAMES)}.")] = "demo",
    seed: Annotated[int, typer.Option(help="Run seed.")] = 0,
    epochs: Annotated[int | None, typer.Option(help="Override the preset's epochs.")] = None,
    set_: Annotated[
        list[str] | None,
        typer.Option("--set", help="Override a config field: KEY=VALUE, e.g. ga.mutation_prob=0.2"),
    ] = None,
    run_dir: Annotated[
        Path | None, typer.Option(help="Run directory (default: a new one under runs/).")
    ] = None,
    register: Annotated[bool, typer.Option(help="Register the final policy in MLflow.")] = True,
    cores: Cores = None,
    env_id: Annotated[
        str | None,
        typer.Option(
            help="Train on this gymnasium environment instead of a built-in benchmark, e.g. "
            "Pendulum-v1 or my_package:MyEnv-v0: its scenario is what it draws from np_random."
        ),
    ] = None,
    failure: Annotated[
        str | None,
        typer.Option(
            help="--env-id: when an episode fails: terminated (default), return_below=R, "
            "info=KEY or function=module:fn, optionally ,timeout=failure."
        ),
    ] = None,
) -> None:
    """Train one (method, seed) run; progress per epoch and GA iteration, then a result table."""
    try:
        overrides = parse_overrides(set_ or [])
        if epochs is not None:
            overrides["epochs"] = epochs
        if failure is not None and env_id is None:
            raise UsageError("failure: only with --env-id (built-in benchmarks define their own)")
        if env_id is not None:
            benchmark = env_id
            if failure is not None:
                overrides["env.failure"] = _parse_failure(failure)
        config = configure(benchmark, preset, method=method, seed=seed, overrides=overrides)
        if run_dir is not None:
            check_output_dir("run_dir", run_dir)
            if RunStore(run_dir).manifest_path.exists():
                raise UsageError(
                    f"run_dir: {run_dir} already holds a run; use `gcurriculum resume {run_dir}`"
                )
        _check_environment(config)
        _check_memory(config)
        _check_warm_start(config)
    except (ConfigError, UsageError) as error:
        raise fail(str(error)) from None
    from flows.genetic_curriculum import default_run_dir

    _run_training(config, str(run_dir) if run_dir else default_run_dir(config), register, cores)


def _parse_failure(text: str) -> dict[str, Any]:
    from schemas.config import FailureSpec

    try:
        return FailureSpec.parse(text).model_dump()
    except ValidationError as error:
        raise UsageError(f"failure: {format_validation_error(error)}") from None
    except ValueError as error:
        raise UsageError(f"failure: {error}") from None


def _check_environment(config: RunConfig) -> None:
    """A gymnasium environment: it can be made, its failure function imported, and the base
    algorithm (SAC / TD3) can act in it (a Box action space)."""
    from schemas.benchmark import is_builtin

    if is_builtin(config.benchmark):
        return
    import gymnasium as gym

    from gc_lib.benchmarks import make_env
    from gc_lib.benchmarks.options import env_kwargs

    try:
        env = make_env(config.benchmark, **env_kwargs(config))
    except ValueError as error:
        raise UsageError(str(error)) from None
    space = env.action_space
    if not isinstance(space, gym.spaces.Box):
        env.close()
        raise UsageError(
            f"env_id: {config.benchmark} has a {type(space).__name__} action space; the base "
            f"algorithms ({config.agent.algorithm.upper()}, SAC / TD3) need a Box"
        )
    if config.env.failure is None:  # the default rule: a failure is a terminated episode
        from gc_lib.benchmarks.gym_env import terminated_episodes

        probes = 4
        if terminated_episodes(env, probes) == 0:
            err.print(
                f"[bold yellow]warning:[/] {escape(config.benchmark)} ended {probes} of {probes} "
                "random-action episodes at its time limit, none by termination: with the "
                "default failure rule (an episode fails when the environment terminates it) "
                "it may never fail, and every failure rate would read 0 %. Say what a failure "
                "is: --failure return_below=R, --failure info=KEY, --failure "
                "function=module:fn, or --failure terminated,timeout=failure",
                highlight=False,
                soft_wrap=True,
            )
    env.close()


@app.command()
def resume(
    run_dir: Annotated[Path, typer.Argument(help="Run directory of an interrupted run.")],
    epochs: Annotated[int | None, typer.Option(help="Extend the run to this many epochs.")] = None,
    from_epoch: Annotated[
        int | None,
        typer.Option(
            help="Roll back to this committed epoch first (the newest two keep what it takes); "
            "the run continues in a new MLflow run."
        ),
    ] = None,
    register: Annotated[bool, typer.Option(help="Register the final policy in MLflow.")] = True,
    cores: Cores = None,
) -> None:
    """Continue a run after its last committed epoch (same MLflow run)."""
    from gc_lib.results.run_store import (
        CheckpointError,
        RollbackError,
        RunDirBusy,
        RunDirError,
        RunStore,
    )

    store = RunStore(run_dir)
    try:
        manifest = store.read_manifest()
        if manifest.tracking_uri and not os.environ.get("MLFLOW_TRACKING_URI"):
            os.environ["MLFLOW_TRACKING_URI"] = manifest.tracking_uri  # resume from anywhere
        config = manifest.config
        if epochs is not None:
            committed = from_epoch if from_epoch is not None else manifest.last_epoch
            if epochs < committed:
                raise UsageError(f"epochs: {epochs} is fewer than the {committed} committed")
            config = config.model_copy(update={"epochs": epochs})
        if from_epoch is not None:
            store.check_free()
            from tasks.finish import roll_back

            roll_back(run_dir, from_epoch)
        else:
            store.verify_checkpoint(manifest.last_epoch)
        store.verify_held_out(config.test_set_size, config.validation_set_size)
    except (RunDirError, CheckpointError, RollbackError, UsageError) as error:
        raise fail(str(error)) from None
    except RunDirBusy as error:
        raise fail(f"run_dir: {error}") from None
    _run_training(config, str(run_dir), register, cores)
