"""The training flow: per epoch generate-curriculum -> train -> evaluate, each a Prefect task.

``genetic_curriculum(config, run_dir)`` trains one (method, seed) run. Calling it again on the
same ``run_dir`` resumes after the last committed epoch; committed epochs are never redone.
It runs on Prefect's local ephemeral server by default and on any server ``PREFECT_API_URL``
points at.
"""

from __future__ import annotations

from datetime import datetime
from pathlib import Path
from typing import Any

from prefect import flow
from prefect.exceptions import TerminationSignal

from gc_lib.methods.registry import configure
from gc_lib.results.run_store import RunStore
from schemas.benchmark import slug
from schemas.config import RunConfig
from schemas.results import RunSummary
from tasks.finish import final_test_task, finalize_run, mark_failed
from tasks.stages import evaluate_task, generate_curriculum_task, prepare_run, train_task


def default_run_dir(config: RunConfig, root: str | Path = "runs") -> str:
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    return str(Path(root) / slug(config.benchmark) / f"{config.method}-seed{config.seed}-{stamp}")


@flow(name="genetic-curriculum", log_prints=False)
def genetic_curriculum(
    config: RunConfig, run_dir: str | None = None, register_model: bool = True
) -> RunSummary:
    """Train ``config.method`` on ``config.benchmark`` for ``config.epochs`` epochs.

    Args:
        config: The full, validated run configuration (a preset plus overrides).
        run_dir: Run directory; an existing one is resumed. Default: a new one under ``runs/``.
        register_model: Log the final policy as a pyfunc model in the MLflow model registry.
    """
    run_dir = run_dir or default_run_dir(config)
    with RunStore(run_dir).lock():
        handle = prepare_run(config, run_dir)
        try:
            for epoch in range(handle.next_epoch, config.epochs + 1):
                generate_curriculum_task(handle, epoch)
                train_task(handle, epoch)
                evaluate_task(handle, epoch)
            final_test_task(handle)
            return finalize_run(handle, register_model)
        except (KeyboardInterrupt, TerminationSignal):  # Ctrl-C, or SIGTERM (docker stop...)
            mark_failed(handle, status="KILLED")
            raise
        except Exception:
            mark_failed(handle)
            raise


@flow(name="train-preset", log_prints=False)
def train_preset(
    benchmark: str = "lunar-lander",
    method: str = "gc",
    preset: str = "demo",
    seed: int = 0,
    overrides: dict[str, Any] | None = None,
    runs_root: str = "runs",
) -> RunSummary:
    """`genetic_curriculum` from a preset and overrides (the deployment's form: every
    parameter is a plain value, as in ``prefect.yaml``). A new run directory each time."""
    config = configure(benchmark, preset, method=method, seed=seed, overrides=overrides or {})
    return genetic_curriculum(config, default_run_dir(config, runs_root))
