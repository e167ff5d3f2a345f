"""Pooling run records into a spec's tables: a record must be one of the spec's runs with the
spec's config; doubles, strangers and gaps are refused, naming what is wrong."""

from __future__ import annotations

from pathlib import Path

import pytest

from experiments.records import RecordError, keep_records, pool_records
from gc_lib.results.run_store import RunStore
from schemas.config import RunConfig
from schemas.presets import build_config
from tests.records import write_record


def _expected() -> dict[tuple[str, int], RunConfig]:
    out = {}
    for label, method in (("gc", "gc"), ("base", "base")):
        for seed in (0, 1):
            config = build_config("lunar-lander", "smoke", method=method, seed=seed)
            out[(label, seed)] = config
    return out


_write = write_record


def test_records_of_the_spec_are_pooled_in_its_order(tmp_path: Path) -> None:
    expected = _expected()
    dirs = [_write(tmp_path, c) for c in reversed(list(expected.values()))]
    RunStore(tmp_path / "gc-seed0").write_test_failures(2, [3, 7])
    pooled = pool_records(expected, dirs)
    assert pooled.complete()
    assert [(r.label, r.seed) for r in pooled.runs] == list(expected)
    keep_records(pooled.runs, tmp_path / "kept")
    kept = sorted(p.name for p in (tmp_path / "kept" / "gc-seed0").iterdir())
    assert kept == ["epochs", "epochs.md", "manifest.json"]  # what rebuilds the tables
    kept_store = RunStore(tmp_path / "kept" / "gc-seed0")
    assert [kept_store.read_test_failures(e) for e in (1, 2)] == [[], [3, 7]]
    assert sorted(p.name for p in (tmp_path / "kept" / "base-seed0").iterdir())[0] == "epochs.md"
    again = pool_records(expected, sorted((tmp_path / "kept").iterdir()))
    assert [r.epochs for r in again.runs] == [r.epochs for r in pooled.runs]


def test_a_record_with_another_config_is_refused_naming_the_field(tmp_path: Path) -> None:
    expected = _expected()
    other = expected[("gc", 1)].model_copy(
        update={"ga": expected[("gc", 1)].ga.model_copy(update={"consumption": "sized"})}
    )
    path = _write(tmp_path, other)
    with pytest.raises(
        RecordError, match=r"gc-seed1: ga.consumption is 'sized' \(the spec: 'generation'\)"
    ):
        pool_records(expected, [path])


def test_doubles_and_strangers_are_refused(tmp_path: Path) -> None:
    expected = _expected()
    first = _write(tmp_path, expected[("gc", 0)])
    second = _write(tmp_path, expected[("gc", 0)], name="copy-of-gc-seed0")
    with pytest.raises(RecordError, match=r"gc seed 0 is recorded twice"):
        pool_records(expected, [first, second])
    stranger = _write(tmp_path, build_config("lunar-lander", "smoke", method="gc", seed=7))
    with pytest.raises(RecordError, match=r"is gc seed 7, which the spec does not have"):
        pool_records(expected, [stranger])


def test_missing_and_unfinished_runs_are_listed(tmp_path: Path) -> None:
    expected = _expected()
    dirs = [_write(tmp_path, expected[("gc", 0)]), _write(tmp_path, expected[("base", 0)], 1)]
    pooled = pool_records(expected, dirs)
    assert not pooled.complete()
    assert [(r.label, r.seed) for r in pooled.runs] == [("gc", 0)]
    assert pooled.unfinished == [("base", 0)]
    assert pooled.missing == [("gc", 1), ("base", 1)]


def test_unfinished_runs_are_tabulated_when_asked_and_the_gaps_are_named(tmp_path: Path) -> None:
    expected = _expected()
    dirs = [
        _write(tmp_path, expected[("gc", 0)]),
        _write(tmp_path, expected[("base", 0)], 1),
        _write(tmp_path, expected[("gc", 1)], 0),
    ]
    pooled = pool_records(expected, dirs)
    assert pooled.unfinished == [("gc", 1), ("base", 0)]
    assert [(r.label, r.seed) for r in pooled.tabulated()] == [("gc", 0)]
    shown = pooled.tabulated(unfinished=True)
    assert [(r.label, r.seed, len(r.epochs)) for r in shown] == [("gc", 0, 2), ("base", 0, 1)]
    assert pooled.gaps() == [
        "base seed 1 (no record)",
        "gc seed 1 (not finished)",
        "base seed 0 (not finished)",
    ]
    # an unfinished run without an epoch has nothing to tabulate: still a gap
    assert pooled.gaps(unfinished=True) == ["base seed 1 (no record)", "gc seed 1 (not finished)"]
    assert pooled.gaps_note(unfinished=True) == (
        "**Partial tables.** Unfinished runs, tabulated with the epochs they have: base seed 0 "
        "(1 of 2 epochs). Their *final* is their last epoch's policy and *selected* their "
        "validation-selected epoch so far, on the per-epoch test set, not the final test set. "
        "Left out: base seed 1 (no record), gc seed 1 (not finished).\n"
    )
    complete = pool_records(expected, [_write(tmp_path / "all", c) for c in expected.values()])
    assert complete.gaps_note(unfinished=True) == ""


def test_a_record_kept_while_its_run_goes_on_is_whole(tmp_path: Path) -> None:
    """The run commits an epoch between pooling and keeping: the kept record has that epoch's
    files and table row, as its copied manifest lists it."""
    expected = _expected()
    source = _write(tmp_path / "live", expected[("gc", 0)], 1)
    pooled = pool_records(expected, [source])
    store = RunStore(source)
    store.write_test_failures(2, [5])
    manifest = store.read_manifest()
    manifest.epochs.append(manifest.epochs[0].model_copy(update={"epoch": 2}))
    store.write_manifest(manifest)
    keep_records(pooled.in_progress, tmp_path / "kept")
    kept = RunStore(tmp_path / "kept" / "gc-seed0")
    assert [e.epoch for e in kept.read_manifest().epochs] == [1, 2]
    assert kept.read_test_failures(2) == [5]
    assert (kept.root / "epochs.md").read_text().splitlines()[-1].startswith("| 2 |")


def test_a_kept_record_further_along_than_its_restarted_run_stays(tmp_path: Path) -> None:
    """A run restarted from scratch (its directory lost with a machine) keeps its first
    execution's record until it is as far along; then its own record replaces it whole."""
    expected = _expected()
    config = expected[("gc", 0)]
    first = _write(tmp_path / "first", config)
    RunStore(first).write_test_failures(config.epochs, [4])
    kept_dir = tmp_path / "kept"
    assert keep_records(pool_records(expected, [first]).runs, kept_dir) == []
    again = _write(tmp_path / "again", config, config.epochs - 1)
    behind = keep_records(pool_records(expected, [again]).in_progress, kept_dir)
    assert behind == [f"gc-seed0 (kept: {config.epochs} epochs, {again}: {config.epochs - 1})"]
    kept = RunStore(kept_dir / "gc-seed0")
    assert kept.read_manifest().final_test is not None
    assert kept.read_test_failures(config.epochs) == [4]
    rerun = _write(tmp_path / "rerun", config)  # as far along: replaces the kept record
    assert keep_records(pool_records(expected, [rerun]).runs, kept_dir) == []
    assert kept.read_test_failures(config.epochs) == []  # the first execution's file is gone


def test_records_pooled_from_the_kept_folder_through_links_are_not_removed(tmp_path: Path) -> None:
    """Kept records and a new run pooled through a folder of links, kept into the records'
    own folder: the kept records stay whole (copying one onto itself once removed it) and
    the new run's is added beside them."""
    expected = _expected()
    kept_dir = tmp_path / "kept"
    first = _write(tmp_path / "live", expected[("gc", 0)])
    RunStore(first).write_test_failures(1, [2, 9])
    keep_records(pool_records(expected, [first]).runs, kept_dir)
    new = _write(tmp_path / "live", expected[("base", 0)])
    links = tmp_path / "links"
    links.mkdir()
    for run_dir in (kept_dir / "gc-seed0", new):
        (links / run_dir.name).symlink_to(run_dir, target_is_directory=True)
    pooled = pool_records(expected, sorted(links.iterdir()))
    assert keep_records(pooled.runs, kept_dir) == []
    assert sorted(p.name for p in kept_dir.iterdir()) == ["base-seed0", "gc-seed0"]
    kept = RunStore(kept_dir / "gc-seed0")
    assert kept.read_manifest() == RunStore(first).read_manifest()
    assert kept.read_test_failures(1) == [2, 9]
    assert keep_records(pool_records(expected, [kept_dir / "gc-seed0"]).runs, kept_dir) == []
    assert kept.read_test_failures(1) == [2, 9]  # kept into its own folder directly, too
