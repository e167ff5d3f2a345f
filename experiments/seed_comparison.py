"""From-scratch rows compared over seeds: each row against the reference row (the spec's
``compared_with``), for the failure rates and rewards of the last epoch's and the selected
policies.

Runs of different rows trained from scratch are independent samples (seed ``k`` of two rows
shares a number, not a start policy), so the comparison is unpaired: each row's mean with its
95 % t-interval over seeds and whether the two intervals are apart (issue 17's "seed-level
intervals apart"), the difference of the means with Welch's 95 % interval and t-test, the
Mann-Whitney U test (exact for small samples, ties included: with 5 seeds a row no seed of
which overlaps the other's reaches p = 2/252 at best), and the ratio of the means (the
paper's claim: GC fails at most half as often as base). Paired re-training has its own table
(`experiments.paired`).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from itertools import combinations
from math import comb

import numpy as np
from scipy.stats import mannwhitneyu, rankdata, t, ttest_ind

from schemas.results import (
    MethodResult,
    SeedComparisonRow,
    SeedDifference,
    SeedEstimate,
    SeedInterval,
)

Bounds = tuple[float, float] | None
RATE: Bounds = (0.0, 1.0)
"""A failure rate's interval is clipped to where a mean of rates can be."""


def seed_interval(values: Sequence[float], bounds: Bounds = None) -> SeedInterval:
    """Mean over seeds and its 95 % t-interval (none for one seed), clipped to ``bounds``."""
    v = np.asarray(values, dtype=np.float64)
    mean = float(v.mean())
    if len(v) < 2:
        return SeedInterval(seeds=len(v), mean=mean, ci_low=None, ci_high=None)
    half = float(t.ppf(0.975, len(v) - 1) * v.std(ddof=1) / math.sqrt(len(v)))
    low, high = mean - half, mean + half
    if bounds is not None:
        low, high = max(low, bounds[0]), min(high, bounds[1])
    return SeedInterval(seeds=len(v), mean=mean, ci_low=low, ci_high=high)


EXACT_LIMIT = 200_000
"""The most splits of the pooled seeds into two rows the Mann-Whitney test enumerates (10
seeds against 10: 184 756); beyond them it takes scipy's normal approximation."""


def mann_whitney_p(a: Sequence[float], b: Sequence[float]) -> float:
    """Two-sided Mann-Whitney U p of two samples, exact where the splits are few enough to
    enumerate: scipy's own exact distribution holds only without ties, and per-seed failure
    rates on a common scenario set tie often (two seeds at 0.12 %), where scipy's default
    falls back on the normal approximation, which is rough at five seeds a row (it gives
    0.057 where the exact p is 0.056, test_seed_comparison). The exact p enumerates every
    split of the pooled values into rows of the two sizes: U is ``a``'s sum of mid-ranks less
    its least possible, and p twice the smaller tail, at most 1."""
    x, y = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    ties = len(np.unique(np.concatenate([x, y]))) < len(x) + len(y)
    if not ties or comb(len(x) + len(y), len(x)) > EXACT_LIMIT:
        return float(mannwhitneyu(x, y, alternative="two-sided").pvalue)
    ranks = rankdata(np.concatenate([x, y]))  # mid-ranks: halves, summed exactly
    observed = ranks[: len(x)].sum()
    sums = np.fromiter(
        (ranks[list(chosen)].sum() for chosen in combinations(range(len(ranks)), len(x))),
        dtype=np.float64,
    )
    tail = min(np.mean(sums <= observed), np.mean(sums >= observed))
    return float(min(1.0, 2 * tail))


def _apart(a: SeedInterval, b: SeedInterval) -> bool:
    if a.ci_low is None or a.ci_high is None or b.ci_low is None or b.ci_high is None:
        return False
    return a.ci_high < b.ci_low or b.ci_high < a.ci_low


def seed_difference(
    row: Sequence[float], reference: Sequence[float], bounds: Bounds = None
) -> SeedDifference:
    """``row`` against ``reference``, two independent samples of per-seed values (each row's
    interval clipped to ``bounds``; the difference's is not)."""
    a, b = np.asarray(row, dtype=np.float64), np.asarray(reference, dtype=np.float64)
    ra, rb = seed_interval(a, bounds), seed_interval(b, bounds)
    low = high = welch_p = None
    if len(a) > 1 and len(b) > 1 and (np.ptp(a) > 0 or np.ptp(b) > 0):
        with warnings.catch_warnings():  # one row without spread: scipy warns, needlessly
            warnings.filterwarnings("ignore", "Precision loss", RuntimeWarning)
            welch = ttest_ind(a, b, equal_var=False)
        interval = welch.confidence_interval(0.95)
        low, high, welch_p = float(interval.low), float(interval.high), float(welch.pvalue)
    return SeedDifference(
        row=ra,
        reference=rb,
        apart=_apart(ra, rb),
        difference=ra.mean - rb.mean,
        ci_low=low,
        ci_high=high,
        welch_p=welch_p,
        mann_whitney_p=mann_whitney_p(a, b),
        ratio=ra.mean / rb.mean if rb.mean != 0 else None,
    )


def _differ(row: SeedEstimate, reference: SeedEstimate, bounds: Bounds = None) -> SeedDifference:
    return seed_difference(row.per_seed, reference.per_seed, bounds)


def seed_rows(
    rows: Sequence[MethodResult], pairs: Sequence[tuple[str, str]]
) -> list[SeedComparisonRow]:
    """Each (row, reference) of ``pairs`` whose both rows are tabulated."""
    by = {r.label: r for r in rows}
    compared = []
    for label, reference in pairs:
        if label not in by or reference not in by:
            continue
        x, y = by[label], by[reference]
        compared.append(
            SeedComparisonRow(
                label=label,
                reference=reference,
                final=_differ(x.failure_rate, y.failure_rate, RATE),
                selected=_differ(x.selected_failure_rate, y.selected_failure_rate, RATE),
                final_reward=_differ(x.reward, y.reward),
                selected_reward=_differ(x.selected_reward, y.selected_reward),
            )
        )
    return compared


def _interval(low: float | None, high: float | None, scale: float, sign: str = "") -> str:
    if low is None or high is None:
        return "—"
    return f"[{scale * low:{sign}.2f}, {scale * high:{sign}.2f}]"


def _p(p: float | None) -> str:
    return "—" if p is None else f"{p:.3g}"


def _line(r: SeedComparisonRow, policy: str, rate: SeedDifference, reward: SeedDifference) -> str:
    ratio = "—" if rate.ratio is None else f"{rate.ratio:.2f}"
    return (
        f"| {r.label} − {r.reference} | {policy} | {rate.row.seeds} / {rate.reference.seeds} "
        f"| {100 * rate.row.mean:.2f} {_interval(rate.row.ci_low, rate.row.ci_high, 100)} "
        f"| {100 * rate.reference.mean:.2f} "
        f"{_interval(rate.reference.ci_low, rate.reference.ci_high, 100)} "
        f"| {'yes' if rate.apart else 'no'} "
        f"| {100 * rate.difference:+.2f} {_interval(rate.ci_low, rate.ci_high, 100, '+')} "
        f"| {_p(rate.welch_p)} | {_p(rate.mann_whitney_p)} | {ratio} "
        f"| {reward.difference:+.2f} {_interval(reward.ci_low, reward.ci_high, 1, '+')} |"
    )


def seed_markdown(rows: Sequence[SeedComparisonRow]) -> str:
    """The seed-level table: two lines (last epoch's and selected policies) per row."""
    lines = [
        "Over seeds (runs from scratch are independent, so not paired): each row's mean "
        "failure rate (%) over its seeds with the 95 % t-interval of that mean (clipped to "
        "0-100), the reference row's, whether the two intervals are apart; the difference "
        "row − reference in percentage points (negative: fewer failures) with Welch's 95 % "
        "interval and t-test p; the Mann-Whitney U p; the ratio of the means; the reward "
        "difference with Welch's 95 % interval.",
        "",
        "| row − reference | policy | seeds | row (%) [95 % CI] | reference (%) [95 % CI] "
        "| apart | difference [Welch 95 % CI] | Welch p | Mann-Whitney p | ratio "
        "| reward difference [Welch 95 % CI] |",
        "|---|---|---|---:|---:|---|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(_line(r, "final", r.final, r.final_reward))
        lines.append(_line(r, "selected", r.selected, r.selected_reward))
    return "\n".join(lines) + "\n"
