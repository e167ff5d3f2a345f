"""Failure overlap: the floor, epoch-to-epoch persistence and overlap across runs, counted
exactly on hand-made failure lists; a record whose lists do not match its manifest is refused."""

from __future__ import annotations

from pathlib import Path

import pytest

from experiments.failure_overlap import (
    RunFailures,
    across_runs,
    floor,
    overlap_markdown,
    persistence,
    run_failures,
)
from gc_lib.results.run_store import RunDirError, RunStore
from gc_lib.rl.scenarios import ScenarioSampler, failure_text, held_out_scenarios
from schemas.presets import build_config
from tests.records import write_record


def _run(label: str, seed: int, *epochs: set[int]) -> RunFailures:
    return RunFailures(label, seed, 10, {e: frozenset(f) for e, f in enumerate(epochs, 1)})


RUNS = [
    _run("base", 0, {0, 1, 2}, {0, 1, 3}),
    _run("base", 1, {0, 5}, {0, 6}),
    _run("gc", 0, {0}, {0, 2, 9}),
]


def test_the_floor_is_what_nearly_every_policy_fails() -> None:
    assert floor(RUNS) == {0}  # 6 of 6 policies; scenarios 1 and 2: 2 of 6 each
    assert floor(RUNS, share=1 / 3) == {0, 1, 2}


def test_persistence_counts_failures_kept_into_the_next_epoch() -> None:
    within = persistence(RUNS[:2], frozenset({0}))
    # base seed 0: {1, 2} -> {1, 3} keeps 1 of 2; seed 1: {5} -> {6} keeps 0 of 1
    assert (within.failed, within.kept, within.next_failed, within.next_scored) == (3, 1, 3, 18)
    assert within.conditional == pytest.approx(1 / 3)
    assert within.marginal == pytest.approx(3 / 18)
    assert within.lift == pytest.approx(2.0)
    assert (persistence(RUNS[:1]).kept, persistence(RUNS[:1]).failed) == (2, 3)  # 0 and 1


def test_across_runs_compares_last_policies_of_different_runs() -> None:
    across = across_runs(RUNS, frozenset({0}))
    # last policies without 0: {1, 3}, {6}, {2, 9}: no scenario shared
    assert (across.failed, across.kept) == (10, 0)
    both = across_runs([_run("a", 0, {1, 2}), _run("a", 1, {2})])
    assert (both.failed, both.kept, both.next_failed, both.next_scored) == (3, 2, 3, 20)


def test_the_table_has_a_row_per_label_and_all() -> None:
    text = overlap_markdown(RUNS)
    assert "3 runs, 6 policies (run × epoch), each on the same 10 test scenarios; 14" in text
    assert "(the floor): 1 scenario(s) (0), 42.9 % of all failures." in text
    assert "| base | 2 | 33.3 % (1 / 3) | 16.7 % | 2.0 |" in text
    assert "| gc | 1 | — (0 / 0) | 22.2 % | — | — | — | — |" in text  # one run: no pairs
    assert text.rstrip().splitlines()[-1].startswith("| all | 3 |")
    # the most failed scenarios per row and over all, described when a describer is given
    assert "  - base (4 policies): 0 (100 %), 1 (50 %), 2 (25 %)," in text
    assert "  - all (6 policies): 0 (100 %), 1 (33 %), 2 (33 %)," in text
    described = overlap_markdown(RUNS, describe=lambda i: f"scenario {i}")
    assert (
        "  - gc (2 policies): 0 (100 %; scenario 0), 2 (50 %; scenario 2), 9 (50 %; scen"
        in described
    )


def test_a_test_scenario_is_described_by_its_failure() -> None:
    sampler = ScenarioSampler("lunar-lander")
    assert sampler.describe(held_out_scenarios("lunar-lander", 5)[4]) == (
        "main_engine at 63 % from step 47"
    )
    assert failure_text({"failure_step": 3}) == ""  # no part, no severity: nothing to say


def test_a_record_must_list_each_epochs_failures_as_its_manifest_counts(tmp_path: Path) -> None:
    config = build_config("lunar-lander", "smoke", method="gc", seed=0)
    root = write_record(tmp_path, config, 2)  # epoch e: 10 e failures of 100
    store = RunStore(root)
    store.write_test_failures(1, list(range(10)))
    with pytest.raises(RunDirError, match=r"0002/test_failures.json does not exist"):
        run_failures(root)
    store.write_test_failures(2, list(range(19)))
    with pytest.raises(RunDirError, match=r"lists 19 failures, the manifest's epoch 2 20"):
        run_failures(root)
    store.write_test_failures(2, list(range(20)))
    run = run_failures(root)
    assert (run.label, run.seed, run.scenarios) == ("gc", 0, 100)
    assert [len(run.by_epoch[e]) for e in (1, 2)] == [10, 20]


def test_since_leaves_out_the_early_epochs_and_their_pairs() -> None:
    run = _run("base", 0, {0, 1}, {0, 2}, {2, 3})
    later = run.since(2)
    assert sorted(later.by_epoch) == [2, 3] and later.by_epoch[2] == {0, 2}
    kept = persistence([later])
    assert (kept.failed, kept.kept) == (2, 1)  # only epoch 2 -> 3: 2 kept, 0 not
    assert (later.label, later.seed, later.scenarios) == ("base", 0, 10)
