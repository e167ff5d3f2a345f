"""Rows from scratch compared over seeds: each row's interval, Welch's interval and test,
Mann-Whitney, the ratio, and the spec's choice of the reference row."""

from __future__ import annotations

from itertools import combinations
from pathlib import Path

import pytest
from pydantic import ValidationError
from scipy.stats import mannwhitneyu, t, ttest_ind

from experiments.comparison import method_results
from experiments.report import write_comparison
from experiments.seed_comparison import (
    RATE,
    mann_whitney_p,
    seed_difference,
    seed_interval,
    seed_rows,
)
from schemas.config import CompareConfig
from schemas.results import FinalTest, RunSummary
from tests.records import evaluation, record, summary

GC = [0.0048, 0.0060, 0.0112, 0.0080, 0.0036]
BASE = [0.0204, 0.0150, 0.0420, 0.0120, 0.0244]


def test_intervals_and_tests_match_scipy() -> None:
    d = seed_difference(GC, BASE)
    welch = ttest_ind(GC, BASE, equal_var=False)
    interval = welch.confidence_interval(0.95)
    assert (d.ci_low, d.ci_high) == pytest.approx((interval.low, interval.high))
    assert d.welch_p == pytest.approx(welch.pvalue)
    assert d.difference == pytest.approx(sum(GC) / 5 - sum(BASE) / 5)
    assert d.ratio == pytest.approx(sum(GC) / sum(BASE))
    # every gc seed below every base seed: the exact two-sided Mann-Whitney p is 2 / C(10, 5)
    assert d.mann_whitney_p == pytest.approx(2 / 252)
    row = seed_interval(GC)
    half = t.ppf(0.975, 4) * (sum((x - row.mean) ** 2 for x in GC) / 4) ** 0.5 / 5**0.5
    assert (row.ci_low, row.ci_high) == pytest.approx((row.mean - half, row.mean + half))
    # yet base's interval (its seeds spread wider) reaches below gc's upper end: not apart
    assert d.reference.ci_low is not None and d.row.ci_high is not None
    assert d.reference.ci_low < d.row.ci_high and not d.apart
    apart = [0.05, 0.06, 0.055, 0.045, 0.05]
    far = seed_difference(GC, apart, RATE)
    assert far.apart and far.ci_high is not None and far.ci_high < 0
    assert far.mann_whitney_p == pytest.approx(2 / 252)  # ties within a row: still exact


def _enumerated_p(a: list[float], b: list[float]) -> float:
    """Two-sided p of U over every split of the pooled values into rows of a's and b's sizes."""
    pooled = a + b

    def u(first: list[float], second: list[float]) -> float:
        return sum((x > y) + 0.5 * (x == y) for x in first for y in second)

    observed = u(a, b)
    splits = [
        u([pooled[i] for i in chosen], [v for i, v in enumerate(pooled) if i not in chosen])
        for chosen in map(set, combinations(range(len(pooled)), len(a)))
    ]
    less = sum(s <= observed for s in splits) / len(splits)
    greater = sum(s >= observed for s in splits) / len(splits)
    return min(1.0, 2 * min(less, greater))


def test_mann_whitney_is_exact_with_ties_across_rows() -> None:
    a = [0.001, 0.002, 0.002, 0.004, 0.005]
    b = [0.002, 0.03, 0.05, 0.04, 0.02]  # 0.002 in both rows: scipy's default approximates
    exact = _enumerated_p(a, b)
    assert exact == pytest.approx(14 / 252)
    assert mann_whitney_p(a, b) == pytest.approx(exact)
    assert mannwhitneyu(a, b).pvalue == pytest.approx(0.0570, abs=1e-4)  # what it replaced
    assert seed_difference(a, b).mann_whitney_p == pytest.approx(exact)
    tied = [0.01, 0.02, 0.02]
    assert mann_whitney_p(tied, tied) == pytest.approx(_enumerated_p(tied, tied)) == 1.0
    one = [0.002]  # a row of one seed, tied with the other's
    assert mann_whitney_p(one, b) == pytest.approx(_enumerated_p(one, b))
    assert mann_whitney_p(b, one) == pytest.approx(_enumerated_p(b, one))


def test_welch_interval_excludes_zero_exactly_when_p_is_below_five_percent() -> None:
    for shift in (0.0, 0.005, 0.008, 0.01, 0.012, 0.02, 0.05):
        d = seed_difference([x + shift for x in GC], BASE)
        assert d.ci_low is not None and d.ci_high is not None and d.welch_p is not None
        assert (d.ci_low > 0 or d.ci_high < 0) == (d.welch_p < 0.05), shift


def test_a_single_seed_or_no_spread_has_no_interval_or_welch_test() -> None:
    one = seed_difference([0.01], BASE)
    assert one.row.ci_low is None and one.ci_low is None and one.welch_p is None
    assert not one.apart and one.row.seeds == 1
    assert one.mann_whitney_p == pytest.approx(mannwhitneyu([0.01], BASE).pvalue)
    flat = seed_difference([0.01, 0.01], [0.02, 0.02])
    assert flat.ci_low is None and flat.welch_p is None
    assert flat.row.ci_low == flat.row.ci_high == pytest.approx(0.01)
    assert flat.apart  # two intervals of no width, apart
    assert seed_difference([0.01, 0.02], [0.0, 0.0]).ratio is None
    # a failure rate's interval stays within 0-1; unbounded ones and the difference do not
    spread = seed_difference([0.0, 0.9], [0.95, 1.0], RATE)
    assert (spread.row.ci_low, spread.reference.ci_high) == (0.0, 1.0)
    assert seed_interval([0.0, 0.9]).ci_low == pytest.approx(0.45 - t.ppf(0.975, 1) * 0.45)
    assert spread.ci_low is not None and spread.ci_low < -1


def _run(label: str, seed: int, final: float, reward: float) -> RunSummary:
    tested = evaluation(final, reward)
    result = FinalTest(scenarios=100, selected_epoch=1, final=tested, selected=evaluation(0.5))
    return summary(label, seed, [record(1)], result, method=label)


def test_rows_from_scratch_are_compared_with_the_spec_reference(tmp_path: Path) -> None:
    spec = CompareConfig(benchmark="lunar-lander", methods=["gc", "base"], seeds=3)
    assert spec.seed_pairs() == [("base", "gc")]
    spec = spec.model_copy(update={"compared_with": "base"})
    assert spec.seed_pairs() == [("gc", "base")] and spec.pairs() == []
    runs = [_run("gc", s, f, 200.0 + s) for s, f in enumerate((0.01, 0.02, 0.03))]
    runs += [_run("base", s, f, 210.0) for s, f in enumerate((0.05, 0.06, 0.1))]
    (row,) = seed_rows(method_results(runs, ["gc", "base"]), spec.seed_pairs())
    assert (row.label, row.reference) == ("gc", "base")
    assert row.final.row.mean == pytest.approx(0.02)
    assert row.final.ratio == pytest.approx(0.02 / 0.07)
    assert row.final_reward.difference == pytest.approx(-9.0)
    assert row.selected.difference == 0.0 and row.selected.ci_low is None
    files = write_comparison(runs, ["gc", "base"], tmp_path, "t", seed_pairs=spec.seed_pairs())
    assert files.over_seeds == [row]
    text = (tmp_path / "results.md").read_text()
    interval = ttest_ind([0.01, 0.02, 0.03], [0.05, 0.06, 0.1], equal_var=False)
    ci = interval.confidence_interval(0.95)
    # base's rewards have no spread: Welch's interval is gc's t-interval (2 degrees of freedom)
    half = t.ppf(0.975, 2) / 3**0.5
    assert "## Differences over seeds\n" in text
    assert (
        f"| gc − base | final | 3 / 3 | 2.00 [{100 * row.final.row.ci_low:.2f}, "
        f"{100 * row.final.row.ci_high:.2f}] | 7.00 [{100 * row.final.reference.ci_low:.2f}, "
        f"{100 * row.final.reference.ci_high:.2f}] | no | -5.00 [{100 * ci.low:+.2f}, "
        f"{100 * ci.high:+.2f}] | {interval.pvalue:.3g} | 0.1 | 0.29 | -9.00 "
        f"[{-9 - half:+.2f}, {-9 + half:+.2f}] |"
    ) in text
    assert "| gc − base | selected | 3 / 3 | 50.00 [50.00, 50.00] |" in text
    # only one row tabulated: no table
    write_comparison(runs[:3], ["gc", "base"], tmp_path / "one", "t", seed_pairs=[("gc", "base")])
    assert "## Differences over seeds" not in (tmp_path / "one" / "results.md").read_text()


def test_compared_with_names_a_row_of_a_grid_from_scratch() -> None:
    with pytest.raises(ValidationError, match="compared_with: no row 'rarl'"):
        CompareConfig(benchmark="lunar-lander", methods=["gc", "base"], compared_with="rarl")
    with pytest.raises(ValidationError, match="compared_with: only from scratch"):
        CompareConfig(
            benchmark="lunar-lander", methods=["gc", "base"], starts=["a"], compared_with="base"
        )
    paired = CompareConfig(benchmark="lunar-lander", methods=["gc", "base"], starts=["a"])
    assert paired.seed_pairs() == [] and paired.pairs() == [("base", "gc")]
    assert CompareConfig(benchmark="lunar-lander", methods=["gc"]).seed_pairs() == []


def test_with_unfinished_runs_tabulated_the_seed_table_compares_the_finished_ones(
    tmp_path: Path,
) -> None:
    """`report --unfinished` tabulates a run with the epochs it has; its early per-epoch
    figure (here 90 % failures) stays out of the seed-level table, which says so."""
    finished = [_run("gc", s, f, 250.0) for s, f in enumerate((0.01, 0.02))]
    finished += [_run("base", s, f, 260.0) for s, f in enumerate((0.05, 0.07))]
    early = summary("gc", 2, [record(1, test=0.9)], None, method="gc")
    runs = [*finished, early]
    files = write_comparison(
        runs, ["gc", "base"], tmp_path, "t", seed_pairs=[("gc", "base")], seed_runs=finished
    )
    (row,) = files.over_seeds
    assert row.final.row.seeds == 2 and row.final.row.mean == pytest.approx(0.015)
    text = (tmp_path / "results.md").read_text()
    assert (
        "## Differences over seeds\n\nOver the finished runs only (4 of the 5 tabulated): an "
        "unfinished run's figures are its epochs so far, on the per-epoch test set.\n"
    ) in text
    assert "| gc − base | final | 2 / 2 | 1.50 [" in text
    assert "| gc | 3 |" in text  # the main table has the unfinished run
    # every run finished: no such line
    write_comparison(finished, ["gc", "base"], tmp_path / "all", "t", seed_pairs=[("gc", "base")],
                     seed_runs=finished)  # fmt: skip
    assert "Over the finished runs only" not in (tmp_path / "all" / "results.md").read_text()
