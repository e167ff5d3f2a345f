"""The paper-shaped table from committed records: exact cells, the states a cell can be in, and
a spec that names what is not there refused in one line."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from experiments.paper_table import build, fill, read_table_spec
from experiments.records import RecordError
from gc_lib.results.run_store import RunStore
from schemas.paper_table import TableCell, TableSpec
from tests.cli import invoke_cli, run_cli

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "docs" / "results"
PAPER = {"failure_rate": {"mean": 0.64, "stderr": 0.02}, "seeds": 10}


def _spec(**fields) -> TableSpec:
    base = {"methods": ["base", "gc", "rarl"], "benchmarks": ["lunar-lander", "hopper"]}
    return TableSpec.model_validate({**base, **fields})


def test_a_cell_is_the_rows_finished_runs_over_seeds() -> None:
    done = fill(TableCell(method="gc", experiment="lunar-lander-paper40"), RESULTS)
    assert done.benchmark == "lunar-lander" and done.budget == "40 × 10 000"
    assert done.result is not None and (done.result.seeds, done.planned) == (5, 5)
    # the failures of 2500 final-test scenarios, seed by seed (each manifest's final_test)
    assert [round(2500 * v) for v in done.result.failure_rate.per_seed] == [12, 11, 14, 3, 12]


def _unfinished_copy(results: Path) -> None:
    """The finished Hopper pilot as an unfinished run: its record copied, its config asking for
    60 epochs where it has 30, its final test not made yet."""
    shutil.copytree(RESULTS / "hopper-pilot", results / "hopper-pilot", dirs_exist_ok=True)
    folder = results / "hopper-pilot"
    spec = folder / "spec.toml"
    spec.write_text(spec.read_text().replace("epochs = 30", "epochs = 60"))
    store = RunStore(folder / "runs" / "base-seed0")
    manifest = store.read_manifest()
    config = manifest.config.model_copy(update={"epochs": 60})
    store.write_manifest(manifest.model_copy(update={"config": config, "final_test": None}))


def test_the_table_puts_ours_beside_the_papers_and_says_what_is_not_run(tmp_path: Path) -> None:
    shutil.copytree(RESULTS / "lunar-lander-paper40", tmp_path / "lunar-lander-paper40")
    _unfinished_copy(tmp_path)
    spec = _spec(
        cells=[
            {"method": "gc", "experiment": "lunar-lander-paper40"},
            {"method": "base", "experiment": "lunar-lander-paper40"},
            {"method": "base", "experiment": "hopper-pilot"},
        ],
        paper={"gc": {"lunar-lander": PAPER}},
    )
    cells, text = build(spec, tmp_path, Path("results"))
    rows = {line.split(" | ")[0].strip("| "): line for line in text.splitlines()[4:7]}
    assert rows["gc"] == ("| gc | **0.42 ± 0.08** (5) | 0.64 ± 0.02 | not run | — |")
    assert (
        rows["base"] == "| base | **3.38 ± 0.81** (5) | — | in progress (1 of 1 runs begun) | — |"
    )
    assert rows["rarl"] == "| rarl | not run | — | not run | — |"
    assert cells[("base", "hopper")].result is None
    detail = [line for line in text.splitlines() if line.startswith("| gc | LunarLander |")]
    assert detail == [
        "| gc | LunarLander | 40 × 10 000 | 5 | 0.42 [0.20, 0.63] | 253.8 [246.6, 260.9] "
        "| 0.50 [0.38, 0.63] | 259.7 [253.1, 266.3] | 0.64 ± 0.02 | — "
        "| [lunar-lander-paper40](results/lunar-lander-paper40/results.md) |"
    ]


@pytest.mark.parametrize(
    ("cells", "message"),
    [
        (
            [{"method": "gc", "experiment": "lunar-lander-paper40", "row": "gc-x"}],
            "cells: lunar-lander-paper40 has no row 'gc-x' (rows: gc, base)",
        ),
        (
            [{"method": "gc", "experiment": "no-such-folder"}],
            "has no spec.toml",
        ),
        (
            [
                {"method": "gc", "experiment": "lunar-lander-paper40"},
                {"method": "gc", "experiment": "lunar-lander-paper40"},
            ],
            "cells: gc on lunar-lander is filled twice",
        ),
    ],
)
def test_a_cell_that_cannot_be_filled_is_named(cells: list, message: str) -> None:
    with pytest.raises(RecordError) as error:
        build(_spec(cells=cells), RESULTS)
    assert message in str(error.value)


def test_a_spec_naming_a_row_or_column_the_table_lacks_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="method 'spdl' is not a row of the table"):
        _spec(cells=[{"method": "spdl", "experiment": "x"}])
    with pytest.raises(ValueError, match="'walker' is not a column"):
        _spec(paper={"gc": {"walker": PAPER}})
    bad = tmp_path / "table.toml"
    bad.write_text('methods = ["gc"]\nbenchmarks = ["lunar-lander"]\ncolour = 1\n')
    with pytest.raises(RecordError, match=r"table: .*colour"):
        read_table_spec(bad)


def test_the_command_prints_the_committed_table_and_refuses_a_bad_spec(tmp_path: Path) -> None:
    shown = run_cli("table", "--links", "results", cwd=ROOT)
    assert shown.returncode == 0, shown.stderr
    assert "| gc | **0.42 ± 0.08** (5) | 0.64 ± 0.02 |" in shown.stdout
    bad = tmp_path / "table.toml"
    bad.write_text("methods = [")
    refused = invoke_cli("table", "--spec", str(bad), cwd=tmp_path)
    assert refused.returncode == 2
    assert refused.stderr.strip().startswith(f"error: table: {bad} cannot be read")
    assert list(tmp_path.iterdir()) == [bad]
