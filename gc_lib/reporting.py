"""Result tables and training-curve plots a person can look at (Markdown, CSV, PNG)."""

from __future__ import annotations

import csv
import io
import textwrap
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from schemas.results import EpochRecord

COLUMNS = (
    "epoch",
    "failure_rate",
    "failure_rate_stderr",
    "mean_reward",
    "reward_stderr",
    "curriculum_size",
    "ga_iterations",
    "mean_genome_length",
    "mean_genetic_distance",
    "curriculum_bred_share",
    "env_steps_total",
    "epoch_seconds",
)


def epoch_rows(records: Sequence[EpochRecord]) -> list[dict[str, float]]:
    """One row of the per-epoch metrics per committed epoch."""
    rows = []
    for record in records:
        metrics = record.metrics()
        rows.append({"epoch": record.epoch, **{c: metrics[c] for c in COLUMNS[1:]}})
    return rows


def epochs_csv(records: Sequence[EpochRecord]) -> str:
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=list(COLUMNS))
    writer.writeheader()
    writer.writerows(epoch_rows(records))
    return out.getvalue()


def epochs_markdown(records: Sequence[EpochRecord]) -> str:
    """Per-epoch table: failure rate and reward with standard errors, GA and curriculum stats."""
    lines = [
        "| epoch | failure rate (%) | reward | curriculum | GA iters | bred | genome len "
        "| genetic dist | env steps |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in epoch_rows(records):
        lines.append(
            f"| {r['epoch']:.0f} | {100 * r['failure_rate']:.1f} ± "
            f"{100 * r['failure_rate_stderr']:.1f} | {r['mean_reward']:.1f} ± "
            f"{r['reward_stderr']:.1f} | {r['curriculum_size']:.0f} | {r['ga_iterations']:.0f} "
            f"| {r['curriculum_bred_share']:.2f} | {r['mean_genome_length']:.1f} "
            f"| {r['mean_genetic_distance']:.2f} | {r['env_steps_total']:.0f} |"
        )
    return "\n".join(lines) + "\n"


def training_curve(records: Sequence[EpochRecord], path: Path, title: str) -> Path:
    """Failure rate (± s.e.) against epochs and against environment steps, and reward."""
    rows = epoch_rows(records)
    epochs = [r["epoch"] for r in rows]
    steps = [r["env_steps_total"] for r in rows]
    fail = [100 * r["failure_rate"] for r in rows]
    fail_se = [100 * r["failure_rate_stderr"] for r in rows]
    reward = [r["mean_reward"] for r in rows]
    reward_se = [r["reward_stderr"] for r in rows]
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    axes[0].errorbar(epochs, fail, yerr=fail_se, marker="o", capsize=3)
    axes[0].set(xlabel="epoch", ylabel="test failure rate (%)", ylim=(0, 100))
    axes[1].errorbar(steps, fail, yerr=fail_se, marker="o", capsize=3)
    axes[1].set(xlabel="environment steps (training + GA)", ylabel="test failure rate (%)")
    axes[1].set_ylim(0, 100)
    axes[2].errorbar(epochs, reward, yerr=reward_se, marker="o", capsize=3, color="tab:green")
    axes[2].set(xlabel="epoch", ylabel="test mean reward")
    return save_figure(fig, axes, path, title)


def save_figure(fig: plt.Figure, axes: Sequence[plt.Axes], path: Path, title: str) -> Path:
    """Grid on every axis, a title (wrapped to the figure's width), tight layout, written as
    PNG and closed."""
    for ax in axes:
        ax.grid(alpha=0.3)
    width = max(40, int(fig.get_figwidth() * 11))  # characters of the default title font
    fig.suptitle(textwrap.fill(title, width))
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
