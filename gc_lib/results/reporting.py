"""Result tables and training-curve plots a person can look at (Markdown, CSV, PNG)."""

from __future__ import annotations

import csv
import io
import textwrap
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

from schemas import metrics as M
from schemas.results import EpochRecord

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure


def pyplot() -> ModuleType:
    """matplotlib's ``pyplot`` on the Agg backend (files, no display), imported here on first
    use rather than at the top: the processes that draw nothing (a run's evaluation workers, a
    killed or resumed run before its end, most commands) do not pay its 0.4 s of imports."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


COLUMNS = (
    "epoch",
    M.FAILURE_RATE,
    M.FAILURE_RATE_STDERR,
    M.REWARD,
    M.REWARD_STDERR,
    M.CURRICULUM_SIZE,
    M.ITERATIONS,
    M.GENOME_LENGTH,
    M.TRAIN_DISTANCE,
    M.BRED_SHARE,
    M.ENV_STEPS_TOTAL,
    M.EPOCH_SECONDS,
)
"""The per-epoch table's columns (metric names, `schemas.metrics`)."""


def epoch_rows(records: Sequence[EpochRecord]) -> list[dict[str, float]]:
    """One row of the per-epoch metrics per committed epoch.

    Args:
        records: the committed epochs' records.
    """
    rows = []
    for record in records:
        metrics = record.metrics()
        rows.append({"epoch": record.epoch, **{c: metrics[c] for c in COLUMNS[1:]}})
    return rows


def epochs_csv(records: Sequence[EpochRecord]) -> str:
    """`epoch_rows` as CSV, one column per `COLUMNS`.

    Args:
        records: the committed epochs' records.
    """
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=list(COLUMNS))
    writer.writeheader()
    writer.writerows(epoch_rows(records))
    return out.getvalue()


def epochs_markdown(records: Sequence[EpochRecord]) -> str:
    """Per-epoch table: failure rate and reward with standard errors, GA and curriculum stats.

    Args:
        records: the committed epochs' records.
    """
    lines = [
        "| epoch | failure rate (%) | reward | curriculum | GA iters | bred | genome len "
        "| genetic dist | env steps |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in epoch_rows(records):
        lines.append(
            f"| {r['epoch']:.0f} | {100 * r[M.FAILURE_RATE]:.1f} ± "
            f"{100 * r[M.FAILURE_RATE_STDERR]:.1f} | {r[M.REWARD]:.1f} ± "
            f"{r[M.REWARD_STDERR]:.1f} | {r[M.CURRICULUM_SIZE]:.0f} | {r[M.ITERATIONS]:.0f} "
            f"| {r[M.BRED_SHARE]:.2f} | {r[M.GENOME_LENGTH]:.1f} "
            f"| {r[M.TRAIN_DISTANCE]:.2f} | {r[M.ENV_STEPS_TOTAL]:.0f} |"
        )
    return "\n".join(lines) + "\n"


def training_curve(records: Sequence[EpochRecord], path: Path, title: str) -> Path:
    """Failure rate (± s.e.) against epochs and against environment steps, and reward.

    Args:
        records: the committed epochs' records.
        path: the PNG file.
        title: the figure's title.
    """
    rows = epoch_rows(records)
    epochs = [r["epoch"] for r in rows]
    steps = [r[M.ENV_STEPS_TOTAL] for r in rows]
    fail = [100 * r[M.FAILURE_RATE] for r in rows]
    fail_se = [100 * r[M.FAILURE_RATE_STDERR] for r in rows]
    reward = [r[M.REWARD] for r in rows]
    reward_se = [r[M.REWARD_STDERR] for r in rows]
    fig, axes = pyplot().subplots(1, 3, figsize=(13, 3.6))
    axes[0].errorbar(epochs, fail, yerr=fail_se, marker="o", capsize=3)
    axes[0].set(xlabel="epoch", ylabel="test failure rate (%)", ylim=(0, 100))
    axes[1].errorbar(steps, fail, yerr=fail_se, marker="o", capsize=3)
    axes[1].set(xlabel="environment steps (training + GA)", ylabel="test failure rate (%)")
    axes[1].set_ylim(0, 100)
    axes[2].errorbar(epochs, reward, yerr=reward_se, marker="o", capsize=3, color="tab:green")
    axes[2].set(xlabel="epoch", ylabel="test mean reward")
    return save_figure(fig, axes, path, title)


def save_figure(fig: Figure, axes: Sequence[Axes], path: Path, title: str) -> Path:
    """Grid on every axis, a title (wrapped to the figure's width), tight layout, written as
    PNG and closed.

    Args:
        fig: the figure.
        axes: its axes.
        path: the PNG file (its directory is made where missing).
        title: the figure's title.
    """
    for ax in axes:
        ax.grid(alpha=0.3)
    width = max(40, int(fig.get_figwidth() * 11))  # characters of the default title font
    fig.suptitle(textwrap.fill(title, width))
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    pyplot().close(fig)
    return path
