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
from gc_lib.comparison import (
    ablation_markdown,
    comparison_curves,
    method_results,
    results_markdown,
)
from gc_lib.run_store import RunDirBusy, RunStore
from schemas.config import CompareConfig, RunConfig
from schemas.presets import build_config
from schemas.results import ComparisonSummary, RunSummary
from tasks import tracking


def run_configs(compare: CompareConfig) -> list[RunConfig]:
    """Every run of the comparison, validated (raises `ConfigError` naming the bad field)."""
    return [
        build_config(
            compare.benchmark, compare.preset, method=m, seed=s, overrides=compare.overrides
        )
        for m in compare.methods
        for s in range(compare.seeds)
    ]


def default_compare_dir(compare: CompareConfig, root: str | Path = "runs") -> str:
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    return str(Path(root) / compare.benchmark / f"compare-{compare.preset}-{stamp}")


@task(name="tabulate-comparison", cache_policy=NO_CACHE)
def tabulate(compare: CompareConfig, runs: list[RunSummary], directory: str) -> ComparisonSummary:
    rows = method_results(runs, compare.methods)
    results_md = results_markdown(rows, compare.benchmark)
    ablation_md = ablation_markdown(rows)
    title = f"{compare.benchmark} · {compare.preset} preset · {compare.seeds} seed(s)"
    out = Path(directory)
    curves = comparison_curves(runs, compare.methods, out / "curves.png", title)
    run_id = tracking.log_comparison(compare, rows, results_md, ablation_md, curves)
    tables_md = f"# {title}\n\n{results_md}\n## Ablation\n\n{ablation_md}"
    (out / "results.md").write_text(
        f"{tables_md}\n![failure rate per epoch and per environment step](curves.png)\n"
    )
    create_table_artifact(
        key=f"{compare.benchmark}-comparison",
        table=[row.model_dump(exclude={"run_ids"}) for row in rows],
        description=f"Reward and failure rate per method ({title})",
    )
    create_markdown_artifact(
        key=f"{compare.benchmark}-comparison-tables",
        markdown=tables_md,
    )
    get_run_logger().info("comparison logged to MLflow run %s", run_id)
    return ComparisonSummary(
        benchmark=compare.benchmark,
        preset=compare.preset,
        mlflow_run_id=run_id,
        rows=rows,
        runs=runs,
    )


@flow(name="compare-methods", log_prints=False)
def compare_methods(compare: CompareConfig, directory: str | None = None) -> ComparisonSummary:
    """Train ``compare.methods`` × ``compare.seeds`` and tabulate them.

    Args:
        compare: Benchmark, methods, number of seeds, preset and overrides.
        directory: Where the runs live (``<method>-seed<k>`` each); an existing one resumes.
    """
    directory = directory or default_compare_dir(compare)
    Path(directory).mkdir(parents=True, exist_ok=True)
    logger = get_run_logger()
    runs = []
    for config in run_configs(compare):
        run_dir = Path(directory) / f"{config.method}-seed{config.seed}"
        store = RunStore(run_dir)
        try:
            store.check_free()
        except RunDirBusy:
            # Another `gcurriculum compare` on this directory is training this run: let it
            # finish, then pick up its result (several processes can share the work).
            logger.info("%s is being trained by another process; waiting for it", run_dir)
            store.check_free(wait=True)
        runs.append(genetic_curriculum(config, str(run_dir), False))
    return tabulate(compare, runs, directory)
