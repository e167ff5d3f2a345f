"""Comparing methods: the paper-style table (reward and failure rate ± standard error per
method), the ablation table with mean genetic distance, and training curves per method."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from gc_lib.reporting import save_figure
from schemas.results import MethodResult, RunSummary


def _stderr(values: np.ndarray) -> float:
    return float(values.std(ddof=1) / np.sqrt(len(values))) if len(values) > 1 else 0.0


def method_results(runs: Sequence[RunSummary], methods: Sequence[str]) -> list[MethodResult]:
    """Final-epoch test results per method, in ``methods`` order.

    With several seeds the standard errors are over seeds (as the paper reports them); with one
    seed they are the test-set errors of that run (binomial for the failure rate).
    """
    by_method: dict[str, list[RunSummary]] = defaultdict(list)
    for run in runs:
        by_method[run.method].append(run)
    rows = []
    for method in methods:
        group = by_method.get(method, [])
        if not group:
            continue
        finals = [r.final for r in group]
        rewards = np.array([f.mean_reward for f in finals])
        fails = np.array([f.failure_rate for f in finals])
        distances = [e.train.mean_genetic_distance for r in group for e in r.epochs]
        several = len(group) > 1
        rows.append(
            MethodResult(
                method=method,
                seeds=len(group),
                run_ids=[r.mlflow_run_id for r in group],
                reward=float(rewards.mean()),
                reward_stderr=_stderr(rewards) if several else finals[0].reward_stderr,
                failure_rate=float(fails.mean()),
                failure_rate_stderr=_stderr(fails) if several else finals[0].failure_rate_stderr,
                mean_genetic_distance=float(np.mean(distances)),
                env_steps=float(np.mean([r.epochs[-1].env_steps_total for r in group])),
                stderr_over="seeds" if several else "test set",
            )
        )
    return rows


def results_markdown(rows: Sequence[MethodResult], benchmark: str) -> str:
    """The paper's Table "Reward and Mean Failure Rate", for one benchmark."""
    lines = [
        f"| method | reward ({benchmark}) | failure rate (%) | seeds | s.e. over |",
        "|---|---:|---:|---:|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r.method} | {r.reward:.2f} ± {r.reward_stderr:.2f} | "
            f"{100 * r.failure_rate:.2f} ± {100 * r.failure_rate_stderr:.2f} | {r.seeds} "
            f"| {r.stderr_over} |"
        )
    return "\n".join(lines) + "\n"


def ablation_markdown(rows: Sequence[MethodResult]) -> str:
    """The paper's ablation table: reward, failure rate and mean genetic distance."""
    lines = [
        "| method | reward | failure rate (%) | genetic distance |",
        "|---|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r.method} | {r.reward:.2f} | {100 * r.failure_rate:.2f} | "
            f"{r.mean_genetic_distance:.2f} |"
        )
    return "\n".join(lines) + "\n"


def comparison_curves(
    runs: Sequence[RunSummary], methods: Sequence[str], path: Path, title: str
) -> Path:
    """Test failure rate per method (mean over seeds, ± s.e. band) against epochs and steps."""
    fig, axes = plt.subplots(1, 2, figsize=(12.5, 4.2))
    for i, method in enumerate(methods):
        color, marker = method_style(i)
        group = [r for r in runs if r.method == method]
        if not group:
            continue
        n = min(len(r.epochs) for r in group)
        fail = np.array([[100 * e.evaluation.failure_rate for e in r.epochs[:n]] for r in group])
        steps = np.array([[e.env_steps_total for e in r.epochs[:n]] for r in group]).mean(0)
        epochs = np.arange(1, n + 1)
        mean = fail.mean(0)
        se = fail.std(0, ddof=1) / np.sqrt(len(group)) if len(group) > 1 else np.zeros(n)
        for ax, x in ((axes[0], epochs), (axes[1], steps)):
            ax.plot(x, mean, color=color, marker=marker, markersize=4, label=method)
            ax.fill_between(x, mean - se, mean + se, color=color, alpha=0.2)
    axes[0].set(xlabel="epoch", ylabel="test failure rate (%)", ylim=(0, 100))
    axes[1].set(
        xlabel="environment steps (training + search, log scale)",
        ylabel="test failure rate (%)",
        xscale="log",
    )
    axes[1].set_ylim(0, 100)
    axes[1].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    return save_figure(fig, axes, path, title)


_MARKERS = ("o", "s", "^", "D", "v", "P", "X")


def method_style(index: int) -> tuple[tuple[float, ...], str]:
    """A colour and marker per method index, distinct for up to 20 methods.

    The dark half of matplotlib's ``tab20`` first, then the light half, with a marker cycle
    of a different period so that no two of the first 20 methods share both.
    """
    palette = plt.get_cmap("tab20").colors
    order = [*range(0, 20, 2), *range(1, 20, 2)]
    return tuple(palette[order[index % 20]]), _MARKERS[index % len(_MARKERS)]
