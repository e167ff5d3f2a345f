"""The training flow: per epoch generate-curriculum -> train -> evaluate -> render its failures,
each a Prefect task.

``genetic_curriculum(config, run_dir)`` trains one (method, seed) run. Calling it again on the
same ``run_dir`` resumes after the last committed epoch; committed epochs are never redone.
It runs on Prefect's local ephemeral server by default and on any server ``PREFECT_API_URL``
points at.

A lone run takes a second core when it finds one free: epoch N's evaluation runs in a worker
process (`tasks.run_workers.RunWorkers`, Prefect's process-pool task runner) while this process
searches and trains epoch N + 1, which only needs epoch N's policy, and draws the failure GIFs
of the epochs evaluated so far. The records are those of the sequential order, seed for seed
(``perf/lone_run.py`` measures both).
"""

from __future__ import annotations

import contextlib
import itertools
from datetime import datetime
from pathlib import Path
from typing import Any

from prefect import flow, get_run_logger
from prefect.exceptions import TerminationSignal
from prefect.futures import PrefectConcurrentFuture

from gc_lib.benchmarks.registry import made_in_any_process
from gc_lib.methods.registry import configure
from gc_lib.results.run_store import RunStore
from gc_lib.system.threads import run_processes
from schemas.benchmark import slug
from schemas.config import RunConfig
from schemas.results import EpochRecord, RunHandle, RunSummary
from tasks.finish import (
    final_test_epochs,
    final_test_part_task,
    final_test_task,
    finalize_run,
    mark_failed,
)
from tasks.run_workers import RunWorkers
from tasks.stages import (
    evaluate_task,
    evaluation_part_task,
    evaluation_rows,
    generate_curriculum_task,
    prepare_run,
    render_task,
    train_task,
    warm_up_task,
)


def default_run_dir(config: RunConfig, root: str | Path = "runs") -> str:
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    return str(Path(root) / slug(config.benchmark) / f"{config.method}-seed{config.seed}-{stamp}")


@flow(name="genetic-curriculum", log_prints=False)
def genetic_curriculum(
    config: RunConfig,
    run_dir: str | None = None,
    register_model: bool = True,
    cores: int | None = None,
) -> RunSummary:
    """Train ``config.method`` on ``config.benchmark`` for ``config.epochs`` epochs.

    Args:
        config: The full, validated run configuration (a preset plus overrides).
        run_dir: Run directory; an existing one is resumed. Default: a new one under ``runs/``.
        register_model: Log the final policy as a pyfunc model in the MLflow model registry.
        cores: Processes (one core each): 1 runs every task in this process; more evaluate
            each epoch in a worker process while this one searches and trains the next, and
            split the final test between them. None: two when this run finds a second core
            unclaimed, else one (`gc_lib.system.threads.run_processes`), and one for an
            environment registered in this process only, which a worker could not make
            (`gc_lib.benchmarks.registry.made_in_any_process`). The records are the same
            whatever the number, seed for seed.
    """
    run_dir = run_dir or default_run_dir(config)
    processes = run_processes(cores)
    if processes > 1 and not made_in_any_process(config.benchmark) and cores is None:
        processes = 1  # a worker could not make an environment registered here only
    with RunStore(run_dir).lock(), contextlib.ExitStack() as stack:
        # the workers start first: their imports and Prefect's first task run go on beside the
        # run's preparation and its first epoch
        workers = stack.enter_context(RunWorkers(processes - 1)) if processes > 1 else None
        handle = prepare_run(config, run_dir)
        try:
            if workers is None:
                for epoch in range(handle.next_epoch, config.epochs + 1):
                    generate_curriculum_task(handle, epoch)
                    train_task(handle, epoch)
                    evaluate_task(handle, epoch)
                    render_task(handle, epoch)
                final_test_task(handle)
            else:
                get_run_logger().info(
                    "%d processes: each epoch is evaluated beside the next one's search and "
                    "training",
                    processes,
                )
                _overlapped(handle, config, workers, processes)
            return finalize_run(handle, register_model)
        except (KeyboardInterrupt, TerminationSignal):  # Ctrl-C, or SIGTERM (docker stop...)
            _stop(workers)
            mark_failed(handle, status="KILLED")
            raise
        except Exception:
            _stop(workers)
            mark_failed(handle)
            raise


def _stop(workers: RunWorkers | None) -> None:
    """Kill the workers before the run records its end: an evaluation still running could
    otherwise commit an epoch after it."""
    if workers is not None:
        workers.kill()


def _overlapped(handle: RunHandle, config: RunConfig, workers: RunWorkers, processes: int) -> None:
    """The epochs with epoch N's evaluation in a worker while this process searches and trains
    epoch N + 1 (both only read epoch N's frozen policy) and renders the failures of the epochs
    evaluated by then; then the last epoch's evaluation and the final test, each split over
    every process.

    Commits stay in order: an evaluation starts once the one before is done (Prefect's
    ``wait_for``). At most two evaluations are pending (one running, one queued) when this
    process starts an epoch, and a failed evaluation stops it at the next epoch's end."""
    for _ in range(processes - 1):
        workers.submit(warm_up_task, {"handle": handle})
    evaluations: list[tuple[int, PrefectConcurrentFuture[EpochRecord]]] = []
    rendered = 0

    def render(wait: bool) -> None:
        """Render, in order, the epochs whose evaluation is done (all of them: ``wait``);
        raises an evaluation's error."""
        nonlocal rendered
        for epoch, evaluation in evaluations[rendered:]:
            if not (wait or evaluation.wrapped_future.done()):
                return
            evaluation.result()
            render_task(handle, epoch)
            rendered += 1

    def shares(size: int) -> list[tuple[int, int]]:
        """``size`` episodes in one consecutive slice per process, the first this one's."""
        bounds = [size * k // processes for k in range(processes + 1)]
        return list(itertools.pairwise(bounds))

    last = None
    for epoch in range(handle.next_epoch, config.epochs + 1):
        generate_curriculum_task(handle, epoch)
        train_task(handle, epoch)
        if len(evaluations) >= 2:
            evaluations[-2][1].result()
        before = [future for _, future in evaluations[-1:]]
        if epoch < config.epochs:
            evaluations.append(
                (
                    epoch,
                    workers.submit(
                        evaluate_task, {"handle": handle, "epoch": epoch}, wait_for=before
                    ),
                )
            )
            render(wait=False)  # while the worker evaluates
            continue
        # the last epoch: nothing is left to train beside it, so this process plays a share
        mine, *theirs = shares(evaluation_rows(handle, epoch))
        parts = [
            workers.submit(
                evaluation_part_task,
                {"handle": handle, "epoch": epoch, "start": start, "stop": stop},
                wait_for=before,
            )
            for start, stop in theirs
        ]
        played = [evaluation_part_task(handle, epoch, *mine)]
        render(wait=True)  # an earlier evaluation's error is raised here, not as its parts'
        evaluate_task(handle, epoch, [*played, *(part.result() for part in parts)])
        last = epoch
    tests = final_test_epochs(RunStore(handle.run_dir).read_manifest(), config)
    if not tests:
        render(wait=True)
        if last is not None:
            render_task(handle, last)
        return
    size = config.final_test_set_size
    mine, *theirs = shares(size)
    queued = {  # the workers' slices first, so that they play while this process renders
        epoch: [
            workers.submit(
                final_test_part_task,
                {"handle": handle, "epoch": epoch, "start": start, "stop": stop},
            )
            for start, stop in theirs
        ]
        for epoch in tests
    }
    render(wait=True)
    if last is not None:
        render_task(handle, last)
    results = {epoch: final_test_part_task(handle, epoch, *mine) for epoch in tests}
    final_test_task(
        handle,
        {
            epoch: [*results[epoch], *(r for part in queued[epoch] for r in part.result())]
            for epoch in tests
        },
    )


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
