"""Paired re-training's statistics: differences start by start, their interval and tests, and
the spec that makes the pairs."""

from __future__ import annotations

import pytest
from pydantic import ValidationError
from scipy.stats import binomtest, ttest_1samp, wilcoxon

from experiments.paired import paired_difference, paired_rows
from schemas.config import CompareConfig
from schemas.results import FinalTest, RunSummary
from tests.records import evaluation, record, summary


def test_the_interval_and_tests_match_scipy() -> None:
    d = [-0.05, -0.02, -0.04, 0.01, -0.03, -0.06, -0.01, -0.02, 0.0, -0.04]
    result = paired_difference(d)
    assert result.mean == pytest.approx(sum(d) / len(d))
    interval = ttest_1samp(d, 0.0).confidence_interval(0.95)
    assert (result.ci_low, result.ci_high) == pytest.approx((interval.low, interval.high))
    assert result.wilcoxon_p == pytest.approx(wilcoxon([x for x in d if x]).pvalue)
    assert (result.fewer, result.more) == (8, 1)
    assert result.sign_p == pytest.approx(binomtest(8, 9, 0.5).pvalue)
    one = paired_difference([0.1])
    assert one.ci_high is None and one.wilcoxon_p == pytest.approx(1.0)
    assert paired_difference([0.0, 0.0]).sign_p == 1.0


def _run(label: str, seed: int, final: float, selected: float) -> RunSummary:
    result = FinalTest(
        scenarios=100, selected_epoch=1, final=evaluation(final), selected=evaluation(selected)
    )
    return summary(label, seed, [record(1)], result, method="gc" if label != "base" else "base")


def test_rows_are_paired_on_the_starts_both_finished() -> None:
    runs = [_run("base", s, 0.2, 0.1) for s in range(3)]
    runs += [_run("gc", s, 0.1 + 0.01 * s, 0.1) for s in (0, 2)]  # gc's start 1 missing
    runs += [_run("gc-x", s, 0.3, 0.1 + 0.1 * s) for s in (0, 1)]
    gc, x_base, x_gc = paired_rows(runs, [("gc", "base"), ("gc-x", "base"), ("gc-x", "gc")])
    assert gc.label == "gc" and gc.reference == "base" and gc.pairs == 2
    assert gc.final.per_pair == pytest.approx([-0.1, -0.08])
    assert gc.selected.per_pair == [0.0, 0.0]
    assert (x_base.pairs, x_gc.pairs) == (2, 1)  # gc-x against gc: start 0 only
    assert x_base.selected.per_pair == pytest.approx([0.0, 0.1])
    assert (x_gc.label, x_gc.reference, x_gc.final.per_pair) == ("gc-x", "gc", [pytest.approx(0.2)])


def test_a_paired_spec_starts_every_row_from_the_same_policies() -> None:
    spec = CompareConfig(
        benchmark="lunar-lander",
        methods=["base", "gc"],
        seeds=2,
        starts=["runs/a", "runs/b"],
        paired_with="base",
    )
    assert spec.reference == "base" and spec.pairs() == [("gc", "base")]
    variant = {"label": "gc-x", "method": "gc", "seeds": 2}
    also = CompareConfig(
        benchmark="lunar-lander",
        methods=["base", "gc"],
        variants=[variant],
        seeds=2,
        starts=["runs/a", "runs/b"],
        also_paired=[("gc-x", "gc"), ("gc", "base")],
    )
    assert also.pairs() == [("gc", "base"), ("gc-x", "base"), ("gc-x", "gc")]
    with pytest.raises(ValidationError, match="also_paired: no row 'gc-y'"):
        CompareConfig(
            benchmark="lunar-lander", methods=["gc"], starts=["a"], also_paired=[("gc-y", "gc")]
        )
    with pytest.raises(ValidationError, match="also_paired: only with starts"):
        CompareConfig(benchmark="lunar-lander", methods=["gc"], also_paired=[("gc", "gc")])
    assert CompareConfig(benchmark="lunar-lander", methods=["gc"]).reference is None
    with pytest.raises(ValidationError, match="starts: 1 start policies, but gc asks for 2 seeds"):
        CompareConfig(benchmark="lunar-lander", methods=["gc"], seeds=2, starts=["runs/a"])
    with pytest.raises(ValidationError, match="paired_with: no row 'rarl'"):
        CompareConfig(benchmark="lunar-lander", methods=["gc"], starts=["a"], paired_with="rarl")
    with pytest.raises(ValidationError, match="init_from comes from starts"):
        CompareConfig(
            benchmark="lunar-lander", methods=["gc"], starts=["a"], overrides={"init_from": "b"}
        )


def test_the_reward_is_paired_too_and_tabulated_with_its_interval() -> None:
    from experiments.paired import paired_markdown
    from tests.records import evaluation, record, summary

    def run(label: str, seed: int, reward: float) -> RunSummary:
        tested = evaluation(0.1, reward=reward)
        result = FinalTest(scenarios=100, selected_epoch=1, final=tested, selected=tested)
        return summary(label, seed, [record(1)], result, method="gc" if label != "base" else "base")

    runs = [run("base", s, 250.0 + s) for s in range(3)]
    runs += [run("gc", s, 240.0 + 2 * s) for s in range(3)]
    (row,) = paired_rows(runs, [("gc", "base")])
    assert row.final_reward is not None and row.final_reward.per_pair == [-10.0, -9.0, -8.0]
    interval = ttest_1samp([-10.0, -9.0, -8.0], 0.0).confidence_interval(0.95)
    assert (row.final_reward.ci_low, row.final_reward.ci_high) == pytest.approx(
        (interval.low, interval.high)
    )
    line = paired_markdown([row]).splitlines()[-1]
    assert line.endswith(
        f"| -9.0 [{interval.low:+.1f}, {interval.high:+.1f}] "
        f"| -9.0 [{interval.low:+.1f}, {interval.high:+.1f}] |"
    )
