"""The comparison flow: every method x seed through the real flow, then the paper's tables."""

from __future__ import annotations

import tomllib
from pathlib import Path

from mlflow import MlflowClient

from experiments.design import run_configs
from flows.compare import compare_methods, submission_order
from gc_lib.methods.registry import METHODS
from gc_lib.results.run_store import RunStore
from schemas import metrics as M
from schemas.config import CompareConfig, Variant
from tasks.tracking import tracking_uri


def test_compare_all_ablations_logs_tables_resumes_and_a_dask_cluster_gives_its_rows(
    mlflow_store: Path,
) -> None:
    """Every method and a variant, serially: rows, MLflow runs, tables and figures, and a resume
    that retrains nothing; then two of its rows on a local Dask cluster of 2 processes: the
    same rows (one serial grid serves both checks)."""
    methods = list(METHODS)
    variant = Variant(
        label="gc-generation", method="gc", overrides={"ga.consumption": "generation"}
    )
    spec = CompareConfig(
        benchmark="lunar-lander",
        methods=methods,
        variants=[variant],
        seeds=1,
        preset="smoke",
        overrides={"epochs": 1},
    )
    directory = mlflow_store / "cmp"
    summary = compare_methods(spec, str(directory))
    assert [row.label for row in summary.rows] == [*methods, "gc-generation"]
    client = MlflowClient(tracking_uri())
    for row in summary.rows:
        run = client.get_run(row.run_ids[0])
        assert run.data.tags["method"] == row.method and run.data.tags["label"] == row.label
        final = run.data.metrics
        # single seed: the run's own values, on its final test set
        assert row.failure_rate.per_seed == [final[M.FINAL_FAILURE_RATE]]
        assert row.selected_failure_rate.mean == final[M.SELECTED_FAILURE_RATE]
        assert row.failure_auc.mean == final[M.FAILURE_RATE]  # one epoch: AUC = its rate
        assert row.stderr_over == "test set" and row.test_scenarios == 8
    generation = RunStore(directory / "gc-generation-seed0").read_manifest()
    assert generation.config.ga.consumption == "generation"
    assert generation.epochs[0].ga.curriculum_size == 8  # M_train, not sized
    poet_epoch = directory / "poet-seed0" / "epochs" / "0001"
    assert (poet_epoch / "poet_0.zip").exists() and (poet_epoch / "policy.zip").exists()
    assert RunStore(directory / "spdl-seed0").read_search_state(1)["distribution"]["mean"]
    by_method = {row.label: row for row in summary.rows}
    rarl = RunStore(directory / "rarl-seed0").read_manifest().epochs[0]
    assert rarl.train.adversary_steps == rarl.train.steps
    assert rarl.env_steps_total == rarl.train.steps + rarl.train.adversary_steps
    assert by_method["single-run"].mean_genetic_distance == 0.0
    assert by_method["single-run"].curriculum_coverage == 1.0
    assert by_method["base"].curriculum_coverage is None
    single = RunStore(directory / "single-run-seed0").read_curriculum(1)
    assert len(single.genomes) == 1
    base = RunStore(directory / "base-seed0").read_manifest().epochs[0]
    assert base.ga.episodes == 0 and base.train.mean_genetic_distance == 17.0

    comparison = client.get_run(summary.mlflow_run_id)
    assert comparison.data.tags["kind"] == "comparison" and "only_seeds" not in comparison.data.tags
    assert comparison.data.params["trained_seeds"] == "0"
    artifacts = {a.path for a in client.list_artifacts(summary.mlflow_run_id, "comparison")}
    assert artifacts == {
        "comparison/spec.json",
        "comparison/results.md",
        "comparison/ablation.md",
        "comparison/rows.json",
        "comparison/over_seeds.md",
        "comparison/curves.png",
        "comparison/tsne.png",
    }
    logged_spec = client.download_artifacts(
        summary.mlflow_run_id, "comparison/spec.json", str(mlflow_store)
    )
    assert CompareConfig.model_validate_json(Path(logged_spec).read_text()) == spec
    table = (directory / "results.md").read_text()
    assert all(f"| {m} |" in table for m in [*methods, "gc-generation"])
    assert "](curves.png)" in table and "](tsne.png)" in table
    # every row from scratch against the first, over its one seed
    assert f"| {methods[1]} − {methods[0]} | final | 1 / 1 |" in table
    assert f"| gc-generation − {methods[0]} | selected | 1 / 1 |" in table
    for figure in ("curves.png", "tsne.png"):
        assert (directory / figure).read_bytes().startswith(b"\x89PNG")

    again = compare_methods(spec, str(directory))  # resume: nothing is retrained
    assert [r.mlflow_run_id for r in again.runs] == [r.mlflow_run_id for r in summary.runs]
    assert [r.epochs for r in again.runs] == [r.epochs for r in summary.runs]

    # two of the grid's rows again, on a local Dask cluster of 2 processes (through a local
    # tracking server over the same SQLite store): the serial rows; a run whose config
    # cannot train fails alone (the cluster's grid has one more row, which cannot train)
    two_rows = spec.model_copy(update={"methods": ["base"]})
    bad = Variant(label="bad", method="gc", overrides={"init_from": "/no/such/dir"})
    with_bad = two_rows.model_copy(update={"variants": [*two_rows.variants, bad]})
    parallel = compare_methods(with_bad, str(mlflow_store / "parallel"), workers=2)
    strip = lambda rows: [r.model_dump(exclude={"run_ids"}) for r in rows]  # noqa: E731
    assert [r.label for r in parallel.rows] == ["base", "gc-generation"]
    assert strip(parallel.rows) == strip([by_method["base"], by_method["gc-generation"]])
    assert len(parallel.failed) == 1 and parallel.failed[0].run_dir.endswith("bad-seed0")
    assert "init_from: no policy.zip in /no/such/dir" in parallel.failed[0].error
    cluster_ids = {r.mlflow_run_id for r in parallel.runs}
    assert len(cluster_ids) == 2 and not cluster_ids & {r.mlflow_run_id for r in summary.runs}
    for run in parallel.runs:  # the server wrote into the same SQLite store
        assert client.get_run(run.mlflow_run_id).info.status == "FINISHED"


def test_workers_get_the_runs_that_do_more_than_train_first_within_each_seed() -> None:
    """Seed by seed, and in a seed every run of a method with work beside training (a GA, an
    adversary, several agents) before base's, the rows' order kept otherwise."""
    assert [m.id for m in METHODS.values() if m.trains_only] == ["base"]
    spec = CompareConfig(
        benchmark="lunar-lander",
        methods=["base", "gc", "rarl"],
        variants=[Variant(label="base-big", method="base", overrides={"agent.batch_size": 64})],
        seeds=2,
        preset="smoke",
    )
    configs = run_configs(spec)
    assert [f"{c.name}-{c.seed}" for c in configs] == [
        "base-0", "gc-0", "rarl-0", "base-big-0", "base-1", "gc-1", "rarl-1", "base-big-1",
    ]  # fmt: skip
    assert [f"{configs[i].name}-{configs[i].seed}" for i in submission_order(configs)] == [
        "gc-0", "rarl-0", "base-0", "base-big-0", "gc-1", "rarl-1", "base-1", "base-big-1",
    ]  # fmt: skip


def test_only_seeds_trains_part_of_the_grid_and_the_spec_report_pools_the_parts(
    mlflow_store: Path,
) -> None:
    """``only_seeds`` trains and tabulates just those seeds' runs; the grid's other seeds,
    trained by a later call into the same directory, pool with them in ``report --spec``."""
    from typer.testing import CliRunner

    from gcurriculum import app

    spec_text = 'benchmark = "lunar-lander"\npreset = "smoke"\nseeds = 2\nmethods = ["base"]\n'
    spec_text += "[overrides]\nepochs = 1\n"
    spec_file = mlflow_store / "spec.toml"
    spec_file.write_text(spec_text)
    spec = CompareConfig.model_validate(tomllib.loads(spec_text))
    directory = mlflow_store / "grid"
    second = compare_methods(spec, str(directory), only_seeds=[1])
    assert [(r.label, r.seed) for r in second.runs] == [("base", 1)]
    assert second.rows[0].seeds == 1
    assert sorted(p.name for p in directory.glob("*-seed*")) == ["base-seed1"]
    logged = MlflowClient(tracking_uri()).get_run(second.mlflow_run_id)
    tags, params = logged.data.tags, logged.data.params
    assert tags["only_seeds"] == "1" and tags["runs"] == second.runs[0].mlflow_run_id
    assert (params["seeds"], params["trained_seeds"]) == ("2", "1")
    assert logged.info.run_name == "compare-smoke-1rows-seeds1of2"
    assert "· seed(s) 1 of 2" in (directory / "results.md").read_text()
    first = compare_methods(spec, str(directory), only_seeds=[0])
    assert [(r.label, r.seed) for r in first.runs] == [("base", 0)]
    result = CliRunner().invoke(
        app,
        [
            "report",
            "--spec",
            str(spec_file),
            "--records",
            str(directory),
            "--out",
            str(mlflow_store / "out"),
        ],
    )
    assert result.exit_code == 0, result.output
    table = (mlflow_store / "out" / "results.md").read_text()
    assert "| base | 2 |" in table and "Partial tables" not in table
