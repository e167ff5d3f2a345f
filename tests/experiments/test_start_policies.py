"""Paired re-training against its start policies, on the committed records of the paired
experiment (docs/results/lunar-lander-paired): the start names, the table's cells, the
differences from each start, the check line, and what is refused."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from experiments.start_policies import start_report
from experiments.store import ExperimentStore

RUNS = Path(__file__).parents[2] / "docs/results/lunar-lander-paired/runs"
STARTS = ["runs/demo/a-seed0/epochs/0010", "runs/demo/b-seed0/epochs/0010"]


def _evaluations(rates: dict[str, float], check: float) -> list[dict[str, Any]]:
    return [{"start": k, "result": {"failure_rate": v}} for k, v in rates.items()] + [
        {"check": "lunar-lander-paired/base-seed0/epochs/0003", "result": {"failure_rate": check}}
    ]


def test_a_start_is_named_after_its_run_directory() -> None:
    assert (
        ExperimentStore.start_name("runs/lunar-lander-paper40/gc-seed2/epochs/0040") == "gc-seed2"
    )
    with pytest.raises(ValueError, match=r"starts: 'gc-seed2/epochs/0040' is not runs/"):
        ExperimentStore.start_name("gc-seed2/epochs/0040")


def test_two_starts_of_one_name_are_refused() -> None:
    starts = [STARTS[0], "runs/demo-rerun/a-seed0/epochs/0010"]
    evaluations = _evaluations({"a-seed0": 0.05}, 0.0216)
    with pytest.raises(ValueError, match=r"'runs/demo/a-seed0/epochs/0010' and 'runs/demo-rerun/a"):
        start_report(starts, ["base"], evaluations, RUNS)


def test_each_row_is_tabulated_against_its_start() -> None:
    # committed: base seed 0 final 2.16 %, seed 1 1.84 %; gc seed 0 1.32 %, seed 1 3.16 %
    report = start_report(
        STARTS, ["base", "gc"], _evaluations({"a-seed0": 0.05, "b-seed0": 0.02}, 0.0216), RUNS
    )
    lines = report.splitlines()
    assert lines[0].endswith("re-evaluated 2.16 %, its record 2.16 %: same scenarios True")
    assert "| 0 | a-seed0 | 5.00 | 2.16 / 2.16 | 1.32 / 1.32 |" in lines
    assert "| 1 | b-seed0 | 2.00 | 1.84 / 1.84 | 3.16 / 3.16 |" in lines
    assert "starts: mean 3.50 %, 2.00-5.00 %" in lines
    # base: (2.16 - 5) and (1.84 - 2) -> mean -1.50; gc: (1.32 - 5) and (3.16 - 2) -> -1.26
    assert any(x.startswith("  base final: -1.50 [") and x.endswith(", 2 / 0 of 2") for x in lines)
    assert any(x.startswith("  gc final: -1.26 [") and x.endswith(", 1 / 1 of 2") for x in lines)


def test_a_check_on_other_scenarios_says_so() -> None:
    report = start_report(
        STARTS, ["base"], _evaluations({"a-seed0": 0.05, "b-seed0": 0.02}, 0.03), RUNS
    )
    assert report.splitlines()[0].endswith("its record 2.16 %: same scenarios False")


def test_a_row_without_runs_shows_dashes_and_no_differences() -> None:
    report = start_report(
        STARTS, ["base", "nothing"], _evaluations({"a-seed0": 0.05, "b-seed0": 0.02}, 0.0216), RUNS
    )
    assert "| 0 | a-seed0 | 5.00 | 2.16 / 2.16 | — |" in report.splitlines()
    assert "  nothing final:" not in report


def test_a_start_the_spec_leaves_out_of_a_row_says_not_run() -> None:
    rates = _evaluations({"a-seed0": 0.05, "b-seed0": 0.02}, 0.0216)
    seeds = {"base": [0, 1], "gc": [1], "later": [0, 1]}
    report = start_report(STARTS, ["base", "gc", "later"], rates, RUNS, seeds).splitlines()
    assert "| 0 | a-seed0 | 5.00 | 2.16 / 2.16 | not run | — |" in report
    assert "| 1 | b-seed0 | 2.00 | 1.84 / 1.84 | 3.16 / 3.16 | — |" in report
    # gc's start-0 record is there but outside its seeds: neither tabulated nor differenced
    assert any(x.startswith("  gc final: +1.16 —, 0 / 1 of 1") for x in report)


def test_a_start_without_an_evaluation_is_refused() -> None:
    with pytest.raises(ValueError, match=r"starts\.jsonl: no evaluation of start b-seed0"):
        start_report(STARTS, ["base"], _evaluations({"a-seed0": 0.05}, 0.0216), RUNS)
