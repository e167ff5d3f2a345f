"""Paired re-training, tabulated: each row against the reference row (and the spec's further
pairs), start policy by start policy (`schemas.config.CompareConfig.starts`).

Runs of different rows with the same seed continued the same start policy with the same seed,
and were tested on the same held-out scenarios, so their difference in failure rate is a
paired observation: the table gives its mean with a 95 % t-interval, the Wilcoxon
signed-rank test and the sign test (how many starts the row made fail less, how many more).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.stats import binomtest, t, wilcoxon

from experiments.comparison import final_and_selected
from schemas.results import PairedDifference, PairedRow, RunSummary


def paired_difference(differences: Sequence[float]) -> PairedDifference:
    """Mean, 95 % t-interval, Wilcoxon and sign tests of paired differences."""
    d = np.asarray(differences, dtype=np.float64)
    n = len(d)
    mean = float(d.mean())
    half = None
    if n > 1:
        half = float(t.ppf(0.975, n - 1) * d.std(ddof=1) / math.sqrt(n))
    nonzero = d[d != 0]
    wilcoxon_p = float(wilcoxon(nonzero).pvalue) if len(nonzero) else 1.0
    fewer, more = int((d < 0).sum()), int((d > 0).sum())
    sign_p = float(binomtest(fewer, fewer + more, 0.5).pvalue) if fewer + more else 1.0
    return PairedDifference(
        per_pair=d.tolist(),
        mean=mean,
        ci_low=None if half is None else mean - half,
        ci_high=None if half is None else mean + half,
        wilcoxon_p=wilcoxon_p,
        fewer=fewer,
        more=more,
        sign_p=sign_p,
    )


def paired_rows(runs: Sequence[RunSummary], pairs: Sequence[tuple[str, str]]) -> list[PairedRow]:
    """Each (row, reference) pair of ``pairs``, on the seeds (starts) both finished."""
    by = {(r.label, r.seed): final_and_selected(r) for r in runs}
    rows = []
    for label, reference in pairs:
        seeds = sorted(s for (lab, s) in by if lab == label and (reference, s) in by)
        if not seeds:
            continue
        final = [by[(label, s)][0].failure_rate - by[(reference, s)][0].failure_rate for s in seeds]
        selected = [
            by[(label, s)][1].failure_rate - by[(reference, s)][1].failure_rate for s in seeds
        ]
        rewards = [
            [by[(label, s)][i].mean_reward - by[(reference, s)][i].mean_reward for s in seeds]
            for i in (0, 1)
        ]
        rows.append(
            PairedRow(
                label=label,
                reference=reference,
                pairs=len(seeds),
                final=paired_difference(final),
                selected=paired_difference(selected),
                final_reward=paired_difference(rewards[0]),
                selected_reward=paired_difference(rewards[1]),
            )
        )
    return rows


def _cell(d: PairedDifference) -> str:
    interval = (
        "—"
        if d.ci_low is None or d.ci_high is None
        else f"[{100 * d.ci_low:+.2f}, {100 * d.ci_high:+.2f}]"
    )
    return (
        f"{100 * d.mean:+.2f} {interval} | {d.wilcoxon_p:.3g} | {d.fewer} / {d.more} "
        f"(p = {d.sign_p:.3g})"
    )


def _reward(d: PairedDifference | None) -> str:
    if d is None:
        return "—"
    if d.ci_low is None or d.ci_high is None:
        return f"{d.mean:+.1f}"
    return f"{d.mean:+.1f} [{d.ci_low:+.1f}, {d.ci_high:+.1f}]"


def paired_markdown(rows: Sequence[PairedRow]) -> str:
    """The paired table: per row, the mean difference in failure rate (percentage points,
    row minus reference; negative: the row fails less) with its interval and tests, and the
    mean difference in reward with its interval."""
    lines = [
        "Paired by start policy (same start, same seed, same test scenarios): the row's "
        "failure rate minus the reference's, in percentage points (negative: fewer failures), "
        "mean [95 % t-interval]; Wilcoxon signed-rank p; starts where the row failed less / "
        "more (sign test p); the row's mean reward minus the reference's, mean [95 % "
        "t-interval] (positive: more reward).",
        "",
        "| row − reference | pairs | final: mean [95 % CI] | Wilcoxon p | fewer / more "
        "| selected: mean [95 % CI] | Wilcoxon p | fewer / more | reward, final [95 % CI] "
        "| reward, selected [95 % CI] |",
        "|---|---:|---:|---:|---|---:|---:|---|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r.label} − {r.reference} | {r.pairs} | {_cell(r.final)} | {_cell(r.selected)} "
            f"| {_reward(r.final_reward)} | {_reward(r.selected_reward)} |"
        )
    return "\n".join(lines) + "\n"
