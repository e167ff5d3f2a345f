"""The MLflow run of kind ``comparison`` names the seeds it tabulates: the whole grid's (up
to its largest row's count, which a variant may raise above the spec's ``seeds``) or the part
``only_seeds`` trained."""

from __future__ import annotations

from pathlib import Path

from mlflow.tracking import MlflowClient

from experiments.report import ComparisonFiles
from schemas.config import CompareConfig
from tasks.tracking import experiment_id, log_comparison, tracking_uri

SPEC = CompareConfig.model_validate(
    {
        "benchmark": "lunar-lander",
        "preset": "smoke",
        "seeds": 1,
        "methods": ["base"],
        "variants": [{"label": "gc-long", "method": "gc", "seeds": 3}],
    }
)


def _files(directory: Path) -> ComparisonFiles:
    curves = directory / "curves.png"
    curves.write_bytes(b"\x89PNG\r\n\x1a\n")
    return ComparisonFiles(
        rows=[],
        results_md="r",
        ablation_md="a",
        tables_md="t",
        results=directory / "results.md",
        curves=curves,
        tsne=None,
    )


def test_a_variant_with_more_seeds_widens_the_logged_grid(mlflow_store: Path) -> None:
    assert SPEC.grid_seeds() == [0, 1, 2]
    client = MlflowClient(tracking_uri())
    whole = client.get_run(log_comparison(SPEC, _files(mlflow_store)))
    assert (whole.data.params["seeds"], whole.data.params["trained_seeds"]) == ("1", "0,1,2")
    assert whole.info.run_name == "compare-smoke-0rows-3seeds"
    assert "only_seeds" not in whole.data.tags
    part = client.get_run(log_comparison(SPEC, _files(mlflow_store), only_seeds=[2, 1]))
    assert (part.data.params["trained_seeds"], part.data.tags["only_seeds"]) == ("1,2", "1,2")
    assert part.info.run_name == "compare-smoke-0rows-seeds1,2of3"


class _LookedBeforeAnotherCreated(MlflowClient):
    """A real client whose first look for an experiment was made just before another process
    created it (what two Dask workers starting a grid's first runs at once do)."""

    looked = False

    def get_experiment_by_name(self, name: str):  # type: ignore[no-untyped-def]
        if not self.looked:
            self.looked = True
            return None
        return super().get_experiment_by_name(name)


def test_an_experiment_created_by_another_process_meanwhile_is_used(mlflow_store: Path) -> None:
    winner = experiment_id(MlflowClient(tracking_uri()), "raced")
    assert experiment_id(_LookedBeforeAnotherCreated(tracking_uri()), "raced") == winner


def test_the_seed_level_table_is_logged_with_the_comparison(mlflow_store: Path) -> None:
    from experiments.seed_comparison import seed_difference, seed_markdown
    from schemas.results import SeedComparisonRow

    d = seed_difference([0.01, 0.02], [0.05, 0.07])
    over = [
        SeedComparisonRow(
            label="gc-long",
            reference="base",
            final=d,
            selected=d,
            final_reward=d,
            selected_reward=d,
        )
    ]
    files = _files(mlflow_store)
    client = MlflowClient(tracking_uri())
    plain = log_comparison(SPEC, files)
    table = {"over_seeds": over, "over_seeds_md": seed_markdown(over)}
    logged = log_comparison(SPEC, ComparisonFiles(**{**files.__dict__, **table}))
    names = {a.path for a in client.list_artifacts(logged, "comparison")}
    assert "comparison/over_seeds.md" in names and "comparison/paired.md" not in names
    assert "comparison/over_seeds.md" not in {
        a.path for a in client.list_artifacts(plain, "comparison")
    }
    text = Path(client.download_artifacts(logged, "comparison/over_seeds.md", str(mlflow_store)))
    assert text.read_text() == seed_markdown(over)
    assert "| gc-long − base | final | 2 / 2 |" in text.read_text()
