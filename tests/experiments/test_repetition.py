"""`run_repetition` and ``gcurriculum repeats`` on a committed record of the 40-epoch grid:
a run repeats a record, timings aside, and the first departure is named exactly."""

from __future__ import annotations

import shutil
from pathlib import Path

from typer.testing import CliRunner

from experiments.repetition import repetition, repetition_text
from gcurriculum import app
from schemas.results import RunManifest

GRID = Path(__file__).parents[2] / "docs/results/lunar-lander-paper40/runs"
RECORD = RunManifest.load(GRID / "base-seed2/manifest.json")


def _changed(epoch: int, **fields: object) -> RunManifest:
    """The record with epoch ``epoch``'s evaluation fields set to ``fields``."""
    epochs = list(RECORD.epochs)
    evaluation = epochs[epoch - 1].evaluation.model_copy(update=fields)
    epochs[epoch - 1] = epochs[epoch - 1].model_copy(update={"evaluation": evaluation})
    return RECORD.model_copy(update={"epochs": epochs})


def test_a_record_repeats_itself_whole() -> None:
    result = repetition(RECORD, RECORD)
    assert (result.repeats, result.epochs_compared, result.final_test_compared) == (True, 40, True)
    assert repetition_text("r", result) == "r: repeats the record (epochs 1-40, and its final test)"


def test_timings_and_another_mlflow_run_do_not_count() -> None:
    epochs = [
        e.model_copy(
            update={
                "eval_seconds": e.eval_seconds + 1,
                "train": e.train.model_copy(update={"seconds": 0.0}),
                "ga": e.ga.model_copy(update={"seconds": 9.0}),
            }
        )
        for e in RECORD.epochs
    ]
    run = RECORD.model_copy(update={"epochs": epochs, "mlflow_run_id": "another"})
    assert repetition(RECORD, run).repeats


def _lineages(record: RunManifest, counts: list[int | None]) -> RunManifest:
    epochs = [
        e.model_copy(update={"ga": e.ga.model_copy(update={"curriculum_lineages": n})})
        for e, n in zip(record.epochs, counts, strict=True)
    ]
    return record.model_copy(update={"epochs": epochs})


def test_a_figure_an_older_record_lacks_is_compared_only_where_both_have_it() -> None:
    assert all(e.ga.curriculum_lineages is None for e in RECORD.epochs)  # made before counted
    counted = _lineages(RECORD, [1] * 40)
    assert repetition(RECORD, counted).repeats and repetition(counted, RECORD).repeats
    other = _lineages(RECORD, [1] * 5 + [2] * 35)
    assert repetition_text("r", repetition(counted, other)) == (
        "r: departs from the record at epoch 6: ga.curriculum_lineages 2, record 1"
    )


def test_a_restart_still_running_is_compared_on_the_epochs_it_has() -> None:
    run = RECORD.model_copy(update={"epochs": RECORD.epochs[:3], "final_test": None})
    result = repetition(RECORD, run)
    assert (result.repeats, result.epochs_compared, result.final_test_compared) == (True, 3, False)
    assert repetition_text("r", result) == "r: repeats the record (epochs 1-3)"
    one = RECORD.model_copy(update={"epochs": RECORD.epochs[:1], "final_test": None})
    assert repetition_text("r", repetition(RECORD, one)) == "r: repeats the record (epoch 1)"
    none = RECORD.model_copy(update={"epochs": [], "final_test": None})
    assert repetition_text("r", repetition(RECORD, none)) == (
        "r: the record's config; no epoch in both yet"
    )


def test_the_first_departing_epoch_and_field_are_named() -> None:
    run = _changed(2, failure_rate=0.1, failures=50)
    later = _changed(5, failure_rate=0.2)
    run = run.model_copy(update={"epochs": [*run.epochs[:4], later.epochs[4], *run.epochs[5:]]})
    result = repetition(RECORD, run)
    assert not result.repeats
    assert result.epochs_compared == 2
    assert result.first_difference == "epoch 2: evaluation.failures 50, record 262"
    assert repetition_text("r", result) == (
        "r: departs from the record at epoch 2: evaluation.failures 50, record 262"
    )


def test_another_config_departs_before_any_epoch() -> None:
    config = RECORD.config.model_copy(update={"seed": 3})
    result = repetition(RECORD, RECORD.model_copy(update={"config": config}))
    assert (result.epochs_compared, result.first_difference) == (0, "config: seed 3, record 2")


def test_a_restart_naming_its_final_tests_epoch_repeats_a_record_that_did_not() -> None:
    """Final tests record the epoch they scored since 2026-12-24; the committed records do not."""
    assert RECORD.final_test is not None and RECORD.final_test.final_epoch is None
    named = RECORD.final_test.model_copy(update={"final_epoch": 40})
    assert repetition(RECORD, RECORD.model_copy(update={"final_test": named})).repeats
    wrong = RECORD.final_test.model_copy(update={"final_epoch": 39})
    both = RECORD.model_copy(update={"final_test": wrong})
    result = repetition(both.model_copy(update={"final_test": named}), both)
    assert result.first_difference == "final test: final_epoch 39, record 40"


def test_a_different_final_test_departs() -> None:
    assert RECORD.final_test is not None
    selected = RECORD.final_test.selected.model_copy(update={"mean_reward": 1.5})
    final_test = RECORD.final_test.model_copy(update={"selected": selected})
    result = repetition(RECORD, RECORD.model_copy(update={"final_test": final_test}))
    expected = RECORD.final_test.selected.mean_reward
    assert result.first_difference == f"final test: selected.mean_reward 1.5, record {expected!r}"


def test_the_command_exits_1_on_a_departure_and_2_without_a_record(tmp_path: Path) -> None:
    same, departs = tmp_path / "same" / "base-seed2", tmp_path / "departs" / "base-seed2"
    shutil.copytree(GRID / "base-seed2", same)
    departs.mkdir(parents=True)
    (departs / "manifest.json").write_text(_changed(1, failures=7).model_dump_json())
    runner = CliRunner()
    ok = runner.invoke(app, ["repeats", str(same), "--records", str(GRID)])
    assert ok.exit_code == 0, ok.output
    assert "base-seed2: repeats the record (epochs 1-40, and its final test)" in ok.output
    bad = runner.invoke(app, ["repeats", str(same), str(departs), "--records", str(GRID)])
    assert bad.exit_code == 1
    assert "departs from the record at epoch 1: evaluation.failures 7, record 449" in bad.output
    missing = tmp_path / "gc-seed9"
    shutil.copytree(same, missing)
    none = runner.invoke(app, ["repeats", str(missing), "--records", str(GRID)])
    assert none.exit_code == 2
    assert f"records: no record of gc-seed9 in {GRID}" in none.output
