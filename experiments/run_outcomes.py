"""Per run of a comparison: whether and when it learned the task (the first epochs whose policy
failed at most half and at most a tenth of the test scenarios) and how the episodes of its
final and selected policies ended (landed / crashed / timeout / out of bounds on LunarLander:
each benchmark's outcomes) and how long they were on average, the table a person reads to tell
a run that hovered to the time limit from one that crashed, or a policy that descends slowly
from one that drops in."""

from __future__ import annotations

from collections.abc import Sequence

from experiments.comparison import final_and_selected
from schemas.results import EvaluationResult, RunSummary

LEARNED = (0.5, 0.1)
"""Test failure rates whose first epoch at or below is reported."""


def _first_epoch(run: RunSummary, rate: float) -> str:
    first = next((e.epoch for e in run.epochs if e.evaluation.failure_rate <= rate), None)
    return "never" if first is None else str(first)


def _outcomes(result: EvaluationResult) -> str:
    return ", ".join(f"{name} {n}" for name, n in sorted(result.outcomes.items(), key=_by_count))


def _by_count(item: tuple[str, int]) -> tuple[int, str]:
    return -item[1], item[0]


def run_outcomes_markdown(runs: Sequence[RunSummary]) -> str:
    """A row per run, in the given order."""
    finished = all(r.final_test is not None for r in runs)
    scored = "the final test set" if finished else "the final test set, or the per-epoch test "
    if not finished:
        scored += "set for a run without one"
    lines = [
        "Per run: the first epoch whose policy failed at most "
        f"{' / '.join(f'{100 * rate:.0f} %' for rate in LEARNED)} of the test scenarios, and "
        f"how the episodes of its last epoch's and its selected policy ended, on {scored} "
        "(most frequent first), and their mean length in steps (last epoch's / selected).",
        "",
        f"| row | seed | epochs | {' | '.join(f'first epoch ≤ {100 * r:.0f} %' for r in LEARNED)} "
        "| last epoch's policy | selected policy | mean episode length |",
        "|---|---:|---:|" + "---:|" * len(LEARNED) + "---|---|---:|",
    ]
    for run in runs:
        final, selected = final_and_selected(run)
        firsts = " | ".join(_first_epoch(run, rate) for rate in LEARNED)
        chosen = run.final_test.selected_epoch if run.final_test else run.selected_epoch
        lines.append(
            f"| {run.label} | {run.seed} | {len(run.epochs)} | {firsts} "
            f"| {_outcomes(final)} | {_outcomes(selected)} (epoch {chosen}) "
            f"| {final.mean_episode_length:.0f} / {selected.mean_episode_length:.0f} |"
        )
    return "\n".join(lines) + "\n"
