"""The curriculum retest table of a comparison: per row, how many of the frozen policy's
curriculum failures the policy trained on them fails again, for the scenarios training played
and those it never met (`gc_lib.results.curriculum_retest` writes each epoch's retest), beside
the same share for the held-out test failures (`experiments.failure_overlap.persistence`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import astuple, dataclass

import numpy as np
from scipy.stats import fisher_exact

from experiments.failure_overlap import Persistence
from schemas.results import CurriculumRetest

BOUNDARY = 10
"""Scenarios each side of where training stopped in the curriculum's order: the last ones it
played and the first ones it did not, about as old in the search (a curriculum in generation
order puts the earliest-found first, so played against unplayed as a whole also compares
early against late finds), as many on both sides of one epoch (fewer where one side is
shorter). Pooled over epochs, played against unplayed as a whole would also weigh epochs
apart: an epoch whose policy fails quickly plays more of its curriculum in its steps."""


@dataclass(frozen=True)
class RetestCounts:
    """A row's retested curricula, summed over epochs: failures of the frozen policy, and how
    many of them the trained policy failed again, for the scenarios training played and for
    those it never met, in all and within `BOUNDARY` of where training stopped."""

    epochs: int = 0
    scenarios: int = 0
    failed_before: int = 0
    played: int = 0
    played_kept: int = 0
    unplayed: int = 0
    unplayed_kept: int = 0
    last_played: int = 0
    last_played_kept: int = 0
    first_unplayed: int = 0
    first_unplayed_kept: int = 0

    def __add__(self, other: RetestCounts) -> RetestCounts:
        return RetestCounts(*(a + b for a, b in zip(astuple(self), astuple(other), strict=True)))


def counts(retest: CurriculumRetest) -> RetestCounts:
    """One epoch's retest as counts (only the frozen policy's failures count)."""
    before, after = set(retest.failed_before), set(retest.failed_after)
    k = retest.played
    w = min(BOUNDARY, k, retest.scenarios - k)  # as many each side: every epoch weighs the same
    groups = (
        retest.order[:k],
        retest.order[k:],
        retest.order[k - w : k],
        retest.order[k : k + w],
    )
    cells = []
    for group in groups:
        failed = before.intersection(group)
        cells += [len(failed), len(failed & after)]
    return RetestCounts(1, retest.scenarios, len(before), *cells)


@dataclass(frozen=True)
class RetestRow:
    """One row of the table: its runs' retests, and their held-out comparison over the same
    epochs (`failure_overlap.persistence` of their test failures)."""

    label: str
    retests: Sequence[CurriculumRetest]
    held_out: Persistence


def _fisher(total: RetestCounts) -> str:
    """Two-sided Fisher's exact p of failed-again among the last played against the first not
    played; a dash without both groups."""
    if not (total.last_played and total.first_unplayed):
        return "—"
    table = [
        [total.last_played_kept, total.last_played - total.last_played_kept],
        [total.first_unplayed_kept, total.first_unplayed - total.first_unplayed_kept],
    ]
    return f"{fisher_exact(table).pvalue:.2f}"


def retest_markdown(rows: Sequence[RetestRow]) -> str:
    """Per row: the frozen policy's share of its own curriculum failed, the share of those
    failures the trained policy fails again (played and not, in all and at the boundary), the
    same for the frozen policy's test failures, and how that share swings from epoch to epoch."""

    def share(kept: int, of: int) -> str:
        return f"{100 * kept / of:.1f} % ({kept} / {of})" if of else "— (0 / 0)"

    lines = [
        "Each epoch's curriculum replayed by the policy it was searched against (*frozen "
        "fails*: the share of the curriculum it fails) and by the policy trained on it: of the "
        "frozen policy's failures, the share the trained policy fails again, among the "
        "scenarios a training episode played and among those training never met, in all and "
        f"for up to {BOUNDARY} each side of where training stopped in the curriculum's order, "
        "as many on both sides of an epoch (*last played*, *first not played*: about as old "
        "in the search; *p*: Fisher's exact test of the two, two-sided); *test*: the same "
        "for the frozen policy's failures on the held-out test set (without the floor); "
        "*per epoch*: the share of the frozen policy's curriculum failures failed again, its "
        "median and range over the epochs.",
        "",
        "| row | epochs | scenarios | frozen fails | played | not played | last played "
        "| first not played | p | test | per epoch |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for row in rows:
        each = [counts(r) for r in row.retests]
        total = sum(each, RetestCounts())
        again = [
            100 * (c.played_kept + c.unplayed_kept) / c.failed_before
            for c in each
            if c.failed_before
        ]
        swing = f"{np.median(again):.0f} % ({min(again):.0f}-{max(again):.0f})" if again else "—"
        held = row.held_out
        lines.append(
            f"| {row.label} | {total.epochs} | {total.scenarios} "
            f"| {share(total.failed_before, total.scenarios)} "
            f"| {share(total.played_kept, total.played)} "
            f"| {share(total.unplayed_kept, total.unplayed)} "
            f"| {share(total.last_played_kept, total.last_played)} "
            f"| {share(total.first_unplayed_kept, total.first_unplayed)} "
            f"| {_fisher(total)} | {share(held.kept, held.failed)} | {swing} |"
        )
    return "\n".join(lines) + "\n"
