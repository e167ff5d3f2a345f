"""How far a comparison's grid of runs is, and how long what is left of it takes.

From the records of a grid (`experiments.records.pool_records`): per run, the epochs it has
committed of those it plans, the minutes an epoch took (the mean of its epochs' recorded GA,
training and evaluation seconds), its last epoch's test failure rate and the minutes it has
left; for the grid, the run-epochs and run-hours left and the wall time on a number of workers.
A run without an epoch yet borrows the mean epoch of its row's runs that have one (else of all
runs that have one). The minutes left follow the row's other runs epoch by epoch where they
have the epochs to come (an epoch's cost grows as the policy fails less and the search needs
more episodes, so a mean of the first epochs says little of the last), scaled by how fast this
run went on the epochs both have; past the epochs they have, the run's own (or borrowed) mean.
The wall time is a list schedule: the unfinished runs with epochs first, one per worker (they
are the ones a resumed comparison continues), then the rest in the spec's order, each to the
first free worker. It counts what the records time, so not the final tests, saving
checkpoints or the flow's own overhead, and it assumes the CPU the epochs were timed on.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass
from statistics import fmean

from experiments.records import PooledRecords, RunKey
from schemas.results import EpochRecord, RunSummary


@dataclass(frozen=True)
class RunProgress:
    label: str
    seed: int
    planned: int
    """Epochs the spec gives the run."""
    done: int
    """Epochs committed."""
    finished: bool
    """Every epoch and the final test done."""
    minutes_per_epoch: float | None
    """The run's own mean epoch, or the one it borrows (None: no run has an epoch)."""
    borrowed: bool
    """``minutes_per_epoch`` is other runs' (this one has no epoch yet)."""
    last_failure_rate: float | None
    """The last committed epoch's test failure rate (None: no epoch)."""
    estimate: float | None = None
    """Minutes left by the row's other runs' epochs (`minutes_left_by_epoch`); None: the
    epochs left at ``minutes_per_epoch``."""

    @property
    def epochs_left(self) -> int:
        return 0 if self.finished else self.planned - self.done

    @property
    def minutes_left(self) -> float | None:
        if self.epochs_left == 0:
            return 0.0
        if self.estimate is not None:
            return self.estimate
        if self.minutes_per_epoch is None:
            return None
        return self.epochs_left * self.minutes_per_epoch


def epoch_minutes(epoch: EpochRecord) -> float:
    """The epoch's recorded GA, training and evaluation time, in minutes."""
    return (epoch.ga.seconds + epoch.train.seconds + epoch.eval_seconds) / 60


def minutes_left_by_epoch(
    own: list[float], others: dict[int, list[float]], planned: int, pace: float | None
) -> float | None:
    """Minutes for epochs ``len(own) + 1 .. planned`` of a run: each epoch the other runs of its
    row have, at their mean for that epoch times this run's speed relative to theirs (its own
    minutes over theirs on the epochs both have; 1 when none), the rest at ``pace``. None when
    an epoch is left that neither covers.

    Args:
        own: the run's committed epochs' minutes, epoch 1 first.
        others: per epoch number, the minutes the row's other runs took for it.
        pace: the run's own or borrowed minutes per epoch (None: none).
    """
    shared = [
        (minutes, fmean(others[epoch])) for epoch, minutes in enumerate(own, 1) if others.get(epoch)
    ]
    scale = sum(m for m, _ in shared) / sum(o for _, o in shared) if shared else 1.0
    total = 0.0
    for epoch in range(len(own) + 1, planned + 1):
        if others.get(epoch):
            total += scale * fmean(others[epoch])
        elif pace is None:
            return None
        else:
            total += pace
    return total


def grid_progress(pooled: PooledRecords) -> list[RunProgress]:
    """Each run of the spec, in the spec's order (see the module)."""
    recorded: dict[RunKey, RunSummary] = {
        (run.label, run.seed): run for run in [*pooled.runs, *pooled.in_progress]
    }
    own = {key: fmean(map(epoch_minutes, run.epochs)) for key, run in recorded.items()}
    by_row: dict[str, list[float]] = {}
    for (label, _), run in recorded.items():
        by_row.setdefault(label, []).extend(map(epoch_minutes, run.epochs))
    every = [minutes for row in by_row.values() for minutes in row]
    finished = {(run.label, run.seed) for run in pooled.runs}
    out = []
    for key, planned in pooled.planned_epochs.items():
        run = recorded.get(key)
        if run is not None:
            minutes: float | None = own[key]
        elif by_row.get(key[0]):
            minutes = fmean(by_row[key[0]])
        else:
            minutes = fmean(every) if every else None
        others: dict[int, list[float]] = {}
        for (label, seed), mate in recorded.items():
            if label == key[0] and seed != key[1]:
                for epoch in mate.epochs:
                    others.setdefault(epoch.epoch, []).append(epoch_minutes(epoch))
        done = [epoch_minutes(e) for e in run.epochs] if run is not None else []
        out.append(
            RunProgress(
                label=key[0],
                seed=key[1],
                planned=planned,
                done=len(done),
                finished=key in finished,
                minutes_per_epoch=minutes,
                borrowed=run is None,
                last_failure_rate=run.epochs[-1].evaluation.failure_rate if run else None,
                estimate=minutes_left_by_epoch(done, others, planned, minutes) if others else None,
            )
        )
    return out


def wall_minutes(progress: list[RunProgress], workers: int) -> float | None:
    """Minutes until the last run is done on ``workers`` workers (the module's list schedule);
    None when a run left has no estimate."""
    if workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    left = [run for run in progress if run.epochs_left > 0]
    if any(run.minutes_left is None for run in left):
        return None
    ordered = [run for run in left if run.done > 0] + [run for run in left if run.done == 0]
    free_at = [0.0] * workers
    for run in ordered:
        start = heapq.heappop(free_at)
        heapq.heappush(free_at, start + (run.minutes_left or 0.0))
    return max(free_at)


def _number(value: float | None, digits: int = 1) -> str:
    return "—" if value is None else f"{value:.{digits}f}"


def progress_markdown(progress: list[RunProgress], workers: int) -> str:
    """A table of the runs, and what is left of the grid on ``workers`` workers."""
    lines = [
        "| row | seed | epochs | last epoch's test failures (%) | minutes per epoch | "
        "minutes left |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for run in progress:
        state = "finished" if run.finished else f"{run.done} / {run.planned}"
        rate = None if run.last_failure_rate is None else 100 * run.last_failure_rate
        pace = _number(run.minutes_per_epoch)
        if run.borrowed and run.minutes_per_epoch is not None:
            pace += " (borrowed)"
        left = _number(run.minutes_left, 0)
        lines.append(f"| {run.label} | {run.seed} | {state} | {_number(rate)} | {pace} | {left} |")
    epochs_left = sum(run.epochs_left for run in progress)
    planned = sum(run.planned for run in progress)
    finished = sum(run.finished for run in progress)
    lines.append("")
    lines.append(
        f"{finished} of {len(progress)} runs finished; {epochs_left} of {planned} run-epochs left."
    )
    if epochs_left:
        minutes = [run.minutes_left for run in progress if run.epochs_left]
        wall = wall_minutes(progress, workers)
        if wall is None:
            lines.append("No estimate of the time left: no run of the grid has an epoch yet.")
        else:
            total = sum(m for m in minutes if m is not None)
            lines.append(
                f"About {total / 60:.1f} run-hours left: {wall / 60:.1f} h on {workers} "
                f"worker{'s' if workers != 1 else ''}, at the recorded pace (not counting the "
                "final tests or the flow's overhead)."
            )
    return "\n".join(lines) + "\n"
