"""Curriculum retests: counted exactly on hand-made retests; replayed for real on a run
directory of real agents and scenarios; refused where there is nothing to replay; kept with
the records."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from pydantic import ValidationError
from stable_baselines3.common.vec_env import DummyVecEnv

from experiments.failure_overlap import Persistence
from experiments.records import keep_records
from experiments.retest import BOUNDARY, RetestRow, counts, retest_markdown
from gc_lib.benchmarks import make_env
from gc_lib.genome.seeding import stream
from gc_lib.results.curriculum_retest import retest_run
from gc_lib.results.run_store import RunDirError, RunStore
from gc_lib.rl.agents import make_agent, save_checkpoint
from gc_lib.rl.scenarios import held_out_scenarios
from schemas import Curriculum
from schemas.presets import build_config
from schemas.results import CurriculumRetest
from tests.records import write_record


def _retest(
    epoch: int, n: int, played: int, before: list[int], after: list[int]
) -> CurriculumRetest:
    return CurriculumRetest(
        epoch=epoch,
        scenarios=n,
        order=list(range(n)),
        played=played,
        failed_before=before,
        failed_after=after,
    )


def test_counts_split_the_frozen_policys_failures_by_whether_training_played_them() -> None:
    n = 2 * BOUNDARY + 10  # 30: 15 played, 15 not
    retest = _retest(1, n, 15, [i for i in range(n) if i != 3], [0, 1, 3, 14, 15, 29])
    c = counts(retest)
    assert (c.epochs, c.scenarios, c.failed_before) == (1, 30, 29)
    assert (c.played, c.played_kept) == (14, 3)  # 3 was never failed: not counted; 0, 1, 14
    assert (c.unplayed, c.unplayed_kept) == (15, 2)  # 15, 29
    assert (c.last_played, c.last_played_kept) == (BOUNDARY, 1)  # 5..14: 14
    assert (c.first_unplayed, c.first_unplayed_kept) == (BOUNDARY, 1)  # 15..24: 15
    short = counts(_retest(1, 12, 9, list(range(12)), [8, 9]))  # 3 unplayed: 3 each side
    assert (short.last_played, short.last_played_kept) == (3, 1)  # 6, 7, 8
    assert (short.first_unplayed, short.first_unplayed_kept) == (3, 1)  # 9, 10, 11
    total = c + counts(_retest(2, 4, 4, [0, 1], [1]))
    assert (total.epochs, total.scenarios, total.played, total.played_kept) == (2, 34, 16, 4)


def test_the_order_decides_which_scenarios_were_played() -> None:
    retest = CurriculumRetest(
        epoch=1, scenarios=4, order=[3, 2, 1, 0], played=1, failed_before=[0, 3], failed_after=[3]
    )
    c = counts(retest)
    assert (c.played, c.played_kept, c.unplayed, c.unplayed_kept) == (1, 1, 1, 0)


def test_the_table_shows_each_share_with_its_counts() -> None:
    rows = [
        RetestRow(
            "gc",
            [_retest(1, 4, 2, [0, 1, 2, 3], [0]), _retest(2, 4, 2, [0, 1, 2], [0, 1, 2])],
            Persistence(failed=8, kept=2, next_failed=8, next_scored=100),
        )
    ]
    text = retest_markdown(rows)
    assert (
        "| gc | 2 | 8 | 87.5 % (7 / 8) | 75.0 % (3 / 4) | 33.3 % (1 / 3) | 75.0 % (3 / 4) "
        "| 33.3 % (1 / 3) | 0.49 | 25.0 % (2 / 8) | 62 % (25-100) |"
    ) in text


@pytest.mark.parametrize(
    ("update", "message"),
    [
        ({"order": [0, 0, 2]}, "order: not a permutation of the 3 scenarios"),
        ({"played": 4}, "played: 4 of 3 scenarios"),
        ({"failed_after": [3]}, "failed_after: indices repeated or outside the curriculum"),
        ({"failed_before": [1, 1]}, "failed_before: indices repeated or outside the curriculum"),
    ],
)
def test_a_retest_file_with_impossible_indices_is_refused(update, message) -> None:
    good = {
        "epoch": 1,
        "scenarios": 3,
        "order": [0, 1, 2],
        "played": 1,
        "failed_before": [0],
        "failed_after": [],
    }
    with pytest.raises(ValidationError, match=message):
        CurriculumRetest.model_validate({**good, **update})


def _run_dir(tmp_path: Path, consumption: str = "generation", method: str = "gc") -> Path:
    """A record of two epochs with real (untrained) agents: epoch 1 the same policy as epoch 0,
    epoch 2 another; each epoch's curriculum six test scenarios, 50 % of them played."""
    config = build_config(
        "lunar-lander", "smoke", method=method, seed=0, overrides={"ga.consumption": consumption}
    )
    root = write_record(tmp_path, config, 2)
    store = RunStore(root)
    manifest = store.read_manifest()
    for record in manifest.epochs:
        record.train.curriculum_coverage = 0.5
        record.ga.curriculum_size = 6
    store.write_manifest(manifest)
    env = DummyVecEnv([lambda: make_env("lunar-lander")])
    for epoch, seed in ((0, 0), (1, 0), (2, 1)):
        store.epoch_dir(epoch).mkdir(parents=True, exist_ok=True)
        save_checkpoint(
            make_agent(config.agent, env, seed=seed), store.epoch_dir(epoch), with_buffer=False
        )
    scenarios = held_out_scenarios("lunar-lander", 6)
    for epoch in (1, 2):
        store.write_curriculum(
            Curriculum(benchmark="lunar-lander", epoch=epoch, method=method, genomes=scenarios)
        )
    return root


def test_retest_replays_each_curriculum_and_writes_it(tmp_path: Path) -> None:
    root = _run_dir(tmp_path)
    seen: list[int] = []
    retests = retest_run(root, done=lambda r: seen.append(r.epoch))
    assert seen == [1, 2] and [r.epoch for r in retests] == [1, 2]
    first, second = retests
    assert (first.scenarios, first.order, first.played) == (6, list(range(6)), 3)
    # epoch 1's policy is epoch 0's: rollouts are deterministic, so it fails the same ones
    assert first.failed_after == first.failed_before
    assert second.failed_before == first.failed_after  # epoch 1's policy again, same scenarios
    assert RunStore(root).read_curriculum_retest(2) == second
    # a second call reads the files instead of replaying: what they say is what it returns
    store = RunStore(root)
    store.write_curriculum_retest(second.model_copy(update={"failed_after": [5]}))
    assert retest_run(root, from_epoch=2)[0].failed_after == [5]


def test_retest_follows_a_shuffled_consumption_order(tmp_path: Path) -> None:
    root = _run_dir(tmp_path, consumption="shuffled")
    first = retest_run(root, from_epoch=1)[0]
    assert first.order == stream(0, "order", 1).permutation(6).tolist() != list(range(6))


def test_retest_needs_a_ga_method_and_the_policies(tmp_path: Path) -> None:
    with pytest.raises(RunDirError, match=r"is a base run; retest replays the curricula of gc"):
        retest_run(_run_dir(tmp_path / "a", method="base"))
    root = _run_dir(tmp_path / "b")
    (RunStore(root).policy_path(0)).unlink()  # epoch 1's curriculum was searched against it
    with pytest.raises(RunDirError, match=r"0000/policy.zip does not exist \(retest needs"):
        retest_run(root)
    assert [r.epoch for r in retest_run(root, from_epoch=2)] == [2]


def test_an_epoch_whose_search_found_nothing_has_nothing_to_retest(tmp_path: Path) -> None:
    root = _run_dir(tmp_path)
    store = RunStore(root)
    manifest = store.read_manifest()
    manifest.epochs[0].ga.curriculum_size = 0  # it trained on random scenarios
    store.write_manifest(manifest)
    store.curriculum_path(1).unlink()
    assert [r.epoch for r in retest_run(root)] == [2]


def test_kept_records_carry_the_retests(tmp_path: Path) -> None:
    root = _run_dir(tmp_path / "runs")
    retest_run(root)
    keep_records([RunStore(root).summary()], tmp_path / "kept")
    kept = tmp_path / "kept" / root.name
    assert not RunStore(kept).policy_path(1).exists()
    assert [r.epoch for r in retest_run(kept)] == [1, 2]  # read from the record, nothing played
    shutil.rmtree(RunStore(kept).epoch_dir(2))
    with pytest.raises(RunDirError, match=r"0002/curriculum.json does not exist"):
        retest_run(kept)
