"""The comparison flow: train every method × seed with one preset, then tabulate.

Each (method, seed) is an ordinary training run (its own MLflow run, in the benchmark's
experiment, same metric names), trained one after the other as subflows. The comparison
itself is one more MLflow run (tag ``kind=comparison``) holding the paper-style table, the
ablation table with mean genetic distance and the training curves, also published as Prefect
artifacts. Calling it again on the same directory resumes: finished runs are reused, an
interrupted one continues after its last committed epoch. Several processes may work on one
directory at once (e.g. one per core, each given the methods in another order, sharing an
MLflow tracking server): a run another process is training is waited for, then reused.
"""

from __future__ import annotations

from contextlib import nullcontext
from datetime import datetime
from pathlib import Path

from prefect import flow, get_run_logger, task
from prefect.artifacts import create_markdown_artifact, create_table_artifact
from prefect.cache_policies import NO_CACHE

from experiments.design import run_configs
from experiments.report import write_comparison
from experiments.store import ExperimentStore
from flows.cluster import (
    check_cluster,
    check_shared_directory,
    dask_runner,
    endpoints,
    environment,
    is_local,
    local_cluster_settings,
    workers_share_this_api,
)
from flows.genetic_curriculum import genetic_curriculum
from gc_lib.methods.registry import get_method
from gc_lib.results.run_store import RunDirBusy, RunStore
from schemas.benchmark import slug
from schemas.config import CompareConfig, RunConfig
from schemas.naming import artifact_key
from schemas.results import ComparisonSummary, FailedRun, RunSummary
from tasks import tracking
from tasks.tracking_server import serving


def default_compare_dir(compare: CompareConfig, root: str | Path = "runs") -> str:
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    return str(Path(root) / slug(compare.benchmark) / f"compare-{compare.preset}-{stamp}")


@task(name="tabulate-comparison", cache_policy=NO_CACHE)
def tabulate(
    compare: CompareConfig,
    runs: list[RunSummary],
    directory: str,
    failed: list[FailedRun],
    only_seeds: list[int] | None = None,
) -> ComparisonSummary:
    total = len(compare.grid_seeds())
    seeds = f"{total} seed(s)"
    if only_seeds is not None:
        seeds = f"seed(s) {', '.join(map(str, sorted(only_seeds)))} of {total}"
    title = f"{compare.benchmark} · {compare.preset} preset · {seeds}"
    files = write_comparison(
        runs,
        compare.labels(),
        Path(directory),
        title,
        pairs=compare.pairs(),
        seed_pairs=compare.seed_pairs(),
    )
    run_id = tracking.log_comparison(compare, files, only_seeds)
    create_table_artifact(
        key=artifact_key(f"{compare.benchmark}-comparison"),
        table=[row.model_dump(exclude={"run_ids"}) for row in files.rows],
        description=f"Reward and failure rate per method ({title})",
    )
    create_markdown_artifact(
        key=artifact_key(f"{compare.benchmark}-comparison-tables"), markdown=files.tables_md
    )
    get_run_logger().info("comparison logged to MLflow run %s", run_id)
    return ComparisonSummary(
        benchmark=compare.benchmark,
        preset=compare.preset,
        mlflow_run_id=run_id,
        rows=files.rows,
        runs=runs,
        failed=failed,
    )


@task(name="train-run", cache_policy=NO_CACHE)
def train_run(config: RunConfig, run_dir: str, servers: dict[str, str]) -> RunSummary:
    """One run of the grid, on a Dask worker process (one core: `gc_lib.system.threads`),
    reporting to ``servers`` (the submitting process's Prefect and MLflow endpoints and
    credentials: a worker started elsewhere has none of its own)."""
    # Imported here: the flow object, pickled to a Dask worker with the module globals of its
    # caller, could not resolve its parameter types (pydantic "not fully defined").
    from flows.genetic_curriculum import genetic_curriculum

    with environment(servers):  # none of it left on a shared worker after the run
        return genetic_curriculum(config, run_dir, False, cores=1)


def submission_order(configs: list[RunConfig]) -> list[int]:
    """The order the grid's runs go to the workers (indices into ``configs``): seed by seed,
    and within a seed the runs of methods that do more than train (`Method.trains_only`) first,
    so the shorter runs come last and fill the workers' gaps. (In `run_configs`' order, a grid
    of base and gc over two seeds on two workers gave one worker both base runs: its lanes
    finished 72 s apart, docs/scaling.md.)"""
    return sorted(
        range(len(configs)),
        key=lambda i: (configs[i].seed, get_method(configs[i].method).trains_only),
    )


@flow(name="run-grid", log_prints=False)
def run_grid(
    configs: list[RunConfig], run_dirs: list[str]
) -> tuple[dict[int, RunSummary], list[FailedRun], list[int]]:
    """Every run as a task on the flow's task runner: (finished by index, failed, busy)."""
    servers = endpoints()
    futures = {
        i: train_run.submit(configs[i], run_dirs[i], servers) for i in submission_order(configs)
    }
    done: dict[int, RunSummary] = {}
    failed: list[FailedRun] = []
    busy: list[int] = []
    for index in range(len(configs)):
        future = futures[index]
        future.wait()
        state = future.state
        if state.is_completed():
            done[index] = future.result()
            continue
        error = state.result(raise_on_failure=False)
        if isinstance(error, RunDirBusy):
            busy.append(index)
        else:
            failed.append(FailedRun(run_dir=run_dirs[index], error=_one_line(error)))
    return done, failed, busy


def _one_line(error: object) -> str:
    text = str(error).strip()
    first = text.splitlines()[0] if text else ""
    return f"{type(error).__name__}: {first}" if first else type(error).__name__


def _serial(
    configs: list[RunConfig], run_dirs: list[str]
) -> tuple[dict[int, RunSummary], list[FailedRun], list[int]]:
    """The runs one after the other in this process; one that fails does not stop the others."""
    done: dict[int, RunSummary] = {}
    failed: list[FailedRun] = []
    busy: list[int] = []
    for index, (config, run_dir) in enumerate(zip(configs, run_dirs, strict=True)):
        try:
            RunStore(run_dir).check_free()
            done[index] = genetic_curriculum(config, run_dir, False)  # alone: maybe 2 cores
        except RunDirBusy:
            busy.append(index)
        except Exception as error:  # a run's failure is reported, the grid goes on
            failed.append(FailedRun(run_dir=run_dir, error=_one_line(error)))
    return done, failed, busy


@flow(name="compare-methods", log_prints=False)
def compare_methods(
    compare: CompareConfig,
    directory: str | None = None,
    workers: int = 1,
    address: str | None = None,
    only_seeds: list[int] | None = None,
) -> ComparisonSummary:
    """Train every row × seed of ``compare`` and tabulate them.

    Args:
        compare: Benchmark, methods and variants, number of seeds, preset and overrides.
        directory: Where the runs live (``<label>-seed<k>`` each); an existing one resumes.
        workers: Runs at a time. 1: one after the other in this process; more: on Prefect's
            Dask task runner, a local cluster of that many single-threaded worker processes.
        address: A Dask scheduler (``tcp://host:8786``) to run on instead of a local cluster.
        only_seeds: Train and tabulate only these seeds' runs (the rest of the grid done
            elsewhere, or later: their records pool with these in `gcurriculum report`).

    With several workers and a SQLite tracking URI (the default ``mlflow.db``), a local MLflow
    tracking server over that database takes every write (`tasks.tracking_server`). A run that
    fails is reported and left out of the tables; the others go on. Several processes may share
    ``directory``: a run another process holds is waited for, then reused.
    """
    # absolute: workers started elsewhere have other working directories
    directory = str(Path(directory or default_compare_dir(compare)).absolute())
    Path(directory).mkdir(parents=True, exist_ok=True)
    logger = get_run_logger()
    configs = run_configs(compare, only_seeds)
    store = ExperimentStore(directory)
    run_dirs = [str(store.run_dir_of(c)) for c in configs]
    parallel = workers > 1 or address is not None
    check_cluster(address)
    if address is not None:
        check_shared_directory(address, Path(directory))
    shared_api = workers_share_this_api() if parallel and is_local(address) else nullcontext()
    with serving(Path(directory)) if parallel else nullcontext(), shared_api:
        if parallel:
            grid = run_grid.with_options(task_runner=dask_runner(workers, address))
            with local_cluster_settings(address):
                done, failed, busy = grid(configs, run_dirs)
        else:
            done, failed, busy = _serial(configs, run_dirs)
        for index in busy:
            # Another `gcurriculum compare` on this directory holds this run: wait for it to
            # let go, then take the run as it left it.
            logger.info("%s is being trained by another process; waiting", run_dirs[index])
            store = RunStore(run_dirs[index])
            store.check_free(wait=True)
            done[index] = store.summary()
        for failure in failed:
            logger.error("run %s failed: %s", failure.run_dir, failure.error)
        runs = [done[i] for i in range(len(configs)) if i in done]
        if not runs:
            raise RuntimeError(f"every run of the comparison failed (first: {failed[0].error})")
        return tabulate(compare, runs, directory, failed, only_seeds)
