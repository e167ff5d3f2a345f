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

from datetime import datetime
from pathlib import Path

from prefect import flow, get_run_logger, task
from prefect.artifacts import create_markdown_artifact, create_table_artifact
from prefect.cache_policies import NO_CACHE

from flows.genetic_curriculum import genetic_curriculum
from gc_lib.comparison_report import write_comparison
from gc_lib.run_store import RunDirBusy, RunStore
from schemas.config import CompareConfig, RunConfig
from schemas.presets import ConfigError, build_config
from schemas.results import ComparisonSummary, RunSummary
from tasks import tracking


def run_configs(compare: CompareConfig) -> list[RunConfig]:
    """Every run of the comparison, seed by seed, validated (`ConfigError` names the field)."""
    rows = compare.rows()
    configs = []
    for seed in range(max(compare.seeds_of(row) for row in rows)):
        for row in rows:
            if seed >= compare.seeds_of(row):
                continue
            overrides = {**compare.overrides, **row.overrides}
            if row.label != row.method:
                overrides["label"] = row.label
            try:
                config = build_config(
                    compare.benchmark,
                    compare.preset,
                    method=row.method,
                    seed=seed,
                    overrides=overrides,
                )
            except ConfigError as error:
                raise ConfigError(f"{row.label}: {error}") from None
            configs.append(config)
    return configs


def run_dir_of(directory: str | Path, config: RunConfig) -> Path:
    """Where a comparison keeps one of its runs."""
    return Path(directory) / f"{config.name}-seed{config.seed}"


def default_compare_dir(compare: CompareConfig, root: str | Path = "runs") -> str:
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    return str(Path(root) / compare.benchmark / f"compare-{compare.preset}-{stamp}")


@task(name="tabulate-comparison", cache_policy=NO_CACHE)
def tabulate(compare: CompareConfig, runs: list[RunSummary], directory: str) -> ComparisonSummary:
    title = f"{compare.benchmark} · {compare.preset} preset · {compare.seeds} seed(s)"
    files = write_comparison(runs, compare.labels(), Path(directory), title)
    run_id = tracking.log_comparison(compare, files)
    create_table_artifact(
        key=f"{compare.benchmark}-comparison",
        table=[row.model_dump(exclude={"run_ids"}) for row in files.rows],
        description=f"Reward and failure rate per method ({title})",
    )
    create_markdown_artifact(key=f"{compare.benchmark}-comparison-tables", markdown=files.tables_md)
    get_run_logger().info("comparison logged to MLflow run %s", run_id)
    return ComparisonSummary(
        benchmark=compare.benchmark,
        preset=compare.preset,
        mlflow_run_id=run_id,
        rows=files.rows,
        runs=runs,
    )


@flow(name="compare-methods", log_prints=False)
def compare_methods(compare: CompareConfig, directory: str | None = None) -> ComparisonSummary:
    """Train every row × seed of ``compare`` and tabulate them.

    Args:
        compare: Benchmark, methods and variants, number of seeds, preset and overrides.
        directory: Where the runs live (``<label>-seed<k>`` each); an existing one resumes.

    Several processes may share ``directory``: each trains the runs no other process holds,
    in the comparison's order, then waits for the ones still held elsewhere.
    """
    directory = directory or default_compare_dir(compare)
    Path(directory).mkdir(parents=True, exist_ok=True)
    logger = get_run_logger()
    configs = run_configs(compare)
    done: dict[int, RunSummary] = {}
    while len(done) < len(configs):
        busy = []
        for index, config in enumerate(configs):
            if index in done:
                continue
            run_dir = run_dir_of(directory, config)
            try:
                RunStore(run_dir).check_free()
                done[index] = genetic_curriculum(config, str(run_dir), False)
            except RunDirBusy:
                busy.append(run_dir)
        if busy:
            # Another `gcurriculum compare` on this directory is training these runs: wait for
            # the first to be let go, then look again (it is reused once finished).
            logger.info("%d run(s) are being trained by another process; waiting", len(busy))
            RunStore(busy[0]).check_free(wait=True)
    return tabulate(compare, [done[i] for i in range(len(configs))], directory)
