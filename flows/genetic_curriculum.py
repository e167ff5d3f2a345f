"""The training flow: per epoch generate-curriculum -> train -> evaluate, each a Prefect task.

``genetic_curriculum(config, run_dir)`` trains one (method, seed) run. Calling it again on the
same ``run_dir`` resumes after the last committed epoch; committed epochs are never redone.
It runs on Prefect's local ephemeral server by default and on any server ``PREFECT_API_URL``
points at.

A lone run takes a second core when it finds one free: epoch N's evaluation runs in a worker
process (`tasks.run_workers.RunWorkers`, Prefect's process-pool task runner) while this process
searches and trains epoch N + 1, which only needs epoch N's policy. The records are those of
the sequential order, seed for seed (``perf/lone_run.py`` measures both).
"""

from __future__ import annotations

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
from gc_lib.rl.rollout import EpisodeResult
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
from tasks.stages import evaluate_task, generate_curriculum_task, prepare_run, train_task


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
    with RunStore(run_dir).lock():
        handle = prepare_run(config, run_dir)
        try:
            if processes == 1:
                for epoch in range(handle.next_epoch, config.epochs + 1):
                    generate_curriculum_task(handle, epoch)
                    train_task(handle, epoch)
                    evaluate_task(handle, epoch)
                final_test_task(handle)
            else:
                get_run_logger().info(
                    "%d processes: each epoch is evaluated beside the next one's search and "
                    "training",
                    processes,
                )
                with RunWorkers(processes - 1) as workers:
                    _overlapped(handle, config, workers, processes)
            return finalize_run(handle, register_model)
        except (KeyboardInterrupt, TerminationSignal):  # Ctrl-C, or SIGTERM (docker stop...)
            mark_failed(handle, status="KILLED")
            raise
        except Exception:
            mark_failed(handle)
            raise


WORKER_SHARE_BESIDE_EVALUATION = 0.2
"""The share of the last policy's final test a worker plays after the last evaluation: about
what evens the two processes out (an evaluation plays some 0.6 as many episodes as the final
test: test, validation and curriculum retest sets against 1000 scenarios in the demo preset)."""


def _overlapped(handle: RunHandle, config: RunConfig, workers: RunWorkers, processes: int) -> None:
    """The epochs with epoch N's evaluation in a worker while this process searches and trains
    epoch N + 1 (both only read epoch N's frozen policy), then the final test: the last
    policy's beside the last evaluation, the selected one's split over every process.

    Commits stay in order: an evaluation starts once the one before is done (Prefect's
    ``wait_for``). At most two evaluations are pending (one running, one queued) when this
    process starts an epoch, and a failed evaluation stops it at the next epoch's end."""
    evaluations: list[PrefectConcurrentFuture[EpochRecord]] = []
    for epoch in range(handle.next_epoch, config.epochs + 1):
        generate_curriculum_task(handle, epoch)
        train_task(handle, epoch)
        if len(evaluations) >= 2:
            evaluations[-2].result()
        for evaluation in evaluations:
            if evaluation.wrapped_future.done():
                evaluation.result()  # raises if it failed
        evaluations.append(
            workers.submit(
                evaluate_task, {"handle": handle, "epoch": epoch}, wait_for=evaluations[-1:]
            )
        )
    size = config.final_test_set_size

    def split(epoch: int, shares: list[float]) -> list[EpisodeResult]:
        """``epoch``'s final test in consecutive slices of these shares: the first played
        here, the others by the workers (queued behind what they run)."""
        bounds = [round(size * sum(shares[:k])) for k in range(len(shares))] + [size]
        slices = list(itertools.pairwise(bounds))
        parts = [
            workers.submit(
                final_test_part_task,
                {"handle": handle, "epoch": epoch, "start": start, "stop": stop},
            )
            for start, stop in slices[1:]
        ]
        mine = final_test_part_task(handle, epoch, *slices[0])
        return [*mine, *(r for part in parts for r in part.result())]

    played: dict[int, list[EpisodeResult]] = {}
    if evaluations and size:  # the last epoch is new: its test goes with its evaluation
        beside = WORKER_SHARE_BESIDE_EVALUATION
        played[config.epochs] = split(config.epochs, [1 - beside, beside])
    for evaluation in evaluations:
        evaluation.result()
    for epoch in final_test_epochs(RunStore(handle.run_dir).read_manifest(), config):
        if epoch not in played:
            played[epoch] = split(epoch, [1 / processes] * processes)
    final_test_task(handle, played)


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
