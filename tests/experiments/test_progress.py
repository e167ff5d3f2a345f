"""A grid's progress: each run's epochs and pace from its record, a run without one borrowing
its row's pace, the minutes left following the row's other runs epoch by epoch, and the wall
time left as a list schedule with the unfinished runs first."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from experiments.progress import (
    RunProgress,
    minutes_left_by_epoch,
    progress_markdown,
    wall_minutes,
)
from gcurriculum import app

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "docs" / "results" / "lunar-lander-paper"


def _run(name: str, done: int, planned: int, minutes: float | None) -> RunProgress:
    return RunProgress(
        label=name,
        seed=0,
        planned=planned,
        done=done,
        finished=False,
        minutes_per_epoch=minutes,
        borrowed=done == 0,
        last_failure_rate=None,
    )


def test_the_unfinished_runs_go_first_then_the_rest_to_the_first_free_worker() -> None:
    waiting = _run("c", 0, 4, 10.0)  # 40 minutes, first in the spec's order
    going = [_run("a", 9, 10, 10.0), _run("b", 8, 10, 5.0)]  # 10 minutes left each
    grid = [waiting, *going]
    assert [run.minutes_left for run in grid] == [40.0, 10.0, 10.0]
    # a and b start at once; c takes the worker freed first: 10 + 40 (not 40 in spec order)
    assert wall_minutes(grid, 2) == 50.0
    assert wall_minutes(grid, 1) == 60.0
    assert wall_minutes(grid, 3) == 40.0
    done = RunProgress("d", 0, 4, 4, True, 3.0, False, 0.01)
    assert done.minutes_left == 0.0 and wall_minutes([done], 2) == 0.0
    assert wall_minutes([*grid, _run("e", 0, 4, None)], 2) is None
    with pytest.raises(ValueError, match="workers must be at least 1, got 0"):
        wall_minutes(grid, 0)
    unknown = progress_markdown([_run("e", 0, 4, None)], 2).splitlines()
    assert unknown[2] == "| e | 0 | 0 / 4 | — | — | — |"
    assert unknown[-1] == "No estimate of the time left: no run of the grid has an epoch yet."


def test_the_epochs_left_cost_what_they_cost_the_rows_other_runs_at_this_runs_speed() -> None:
    # this run took 2 and 4 minutes where the others took 1 and 2: twice as slow, so their
    # epochs 3 and 4 (mean 4, 6) cost 8 and 12 here; epoch 5, which none has, the own pace
    others = {1: [1.0], 2: [2.0], 3: [3.0, 5.0], 4: [6.0]}
    assert minutes_left_by_epoch([2.0, 4.0], others, 5, 10.0) == 8.0 + 12.0 + 10.0
    assert minutes_left_by_epoch([], others, 2, 10.0) == 3.0  # no epoch yet: theirs as they are
    assert minutes_left_by_epoch([2.0, 4.0], others, 5, None) is None
    later = RunProgress("a", 1, 5, 2, False, 3.0, False, 0.1, estimate=30.0)
    assert later.minutes_left == 30.0 and wall_minutes([later], 1) == 30.0


def _pace(manifest: Path) -> tuple[float, float]:
    """Mean recorded minutes per epoch and the last epoch's test failure rate."""
    epochs = json.loads(manifest.read_text())["epochs"]
    seconds = [e["ga"]["seconds"] + e["train"]["seconds"] + e["eval_seconds"] for e in epochs]
    return sum(seconds) / len(seconds) / 60, epochs[-1]["evaluation"]["failure_rate"]


def test_progress_of_the_committed_paper_grid(monkeypatch: pytest.MonkeyPatch) -> None:
    """Seed 0 of both rows finished (80 epochs), seeds 1-4 without records."""
    monkeypatch.setenv("COLUMNS", "200")
    result = CliRunner().invoke(
        app,
        [
            "progress",
            "--spec",
            str(PAPER / "spec.toml"),
            "--records",
            str(PAPER / "runs"),
            "--workers",
            "2",
        ],
    )
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    gc, gc_rate = _pace(PAPER / "runs" / "gc-seed0" / "manifest.json")
    base, base_rate = _pace(PAPER / "runs" / "base-seed0" / "manifest.json")
    assert f"| gc | 0 | finished | {100 * gc_rate:.1f} | {gc:.1f} | 0 |" in lines
    assert f"| base | 0 | finished | {100 * base_rate:.1f} | {base:.1f} | 0 |" in lines
    for seed in range(1, 5):
        assert f"| gc | {seed} | 0 / 80 | — | {gc:.1f} (borrowed) | {80 * gc:.0f} |" in lines
        assert f"| base | {seed} | 0 / 80 | — | {base:.1f} (borrowed) | {80 * base:.0f} |" in lines
    assert "2 of 10 runs finished; 640 of 800 run-epochs left." in lines
    # gc and base alternate in the spec's order: each worker gets two of each
    total = 4 * 80 * (gc + base)
    assert lines[-1].startswith(
        f"About {total / 60:.1f} run-hours left: {total / 2 / 60:.1f} h on 2 workers"
    )


def test_without_a_spec_the_runs_are_the_records_there() -> None:
    result = CliRunner().invoke(app, ["progress", "--records", str(PAPER / "runs")])
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert [line.split(" | ")[:3] for line in lines[2:4]] == [
        ["| base", "0", "finished"],
        ["| gc", "0", "finished"],
    ]
    assert lines[-1] == "2 of 2 runs finished; 0 of 160 run-epochs left."
