"""Comparing methods: the paper-style table (reward and failure rate ± standard error per
method), the ablation table with mean genetic distance, and training curves per method."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from gc_lib.results.reporting import pyplot, save_figure
from schemas.results import EvaluationResult, MethodResult, RunSummary, SeedEstimate


def _stderr(values: np.ndarray) -> float:
    return float(values.std(ddof=1) / np.sqrt(len(values))) if len(values) > 1 else 0.0


def seed_estimate(values: Sequence[float], single_stderr: float) -> SeedEstimate:
    """Mean and s.e. over seeds (``single_stderr``, a test-set error, for one seed)."""
    arr = np.asarray(values, dtype=np.float64)
    stderr = _stderr(arr) if len(arr) > 1 else single_stderr
    return SeedEstimate(mean=float(arr.mean()), stderr=stderr, per_seed=[float(v) for v in arr])


def final_and_selected(run: RunSummary) -> tuple[EvaluationResult, EvaluationResult]:
    """The last epoch's and the validation-selected epoch's policy on the final test set, or
    (without one) on the per-epoch test set."""
    if run.final_test is not None:
        return run.final_test.final, run.final_test.selected
    by_epoch = {e.epoch: e.evaluation for e in run.epochs}
    return run.final, by_epoch[run.selected_epoch]


def failure_auc(run: RunSummary) -> float:
    """Mean per-epoch test failure rate: the area under the failure curve over the epochs."""
    return float(np.mean([e.evaluation.failure_rate for e in run.epochs]))


def _mean(values: Sequence[float]) -> float | None:
    return float(np.mean(values)) if values else None


def method_results(runs: Sequence[RunSummary], labels: Sequence[str]) -> list[MethodResult]:
    """One row per label (in ``labels`` order) over its runs, sorted by seed.

    With several seeds the standard errors are over seeds (as the paper reports them); with one
    seed they are the test-set errors of that run (binomial for the failure rate).
    """
    by_label: dict[str, list[RunSummary]] = defaultdict(list)
    for run in runs:
        by_label[run.label].append(run)
    rows = []
    for label in labels:
        group = sorted(by_label.get(label, []), key=lambda r: r.seed)
        if not group:
            continue
        tested = [final_and_selected(r) for r in group]
        final = [t[0] for t in tested]
        selected = [t[1] for t in tested]
        epochs = [e for r in group for e in r.epochs]
        coverage = [e.train.curriculum_coverage for e in epochs]
        searched = [e for e in epochs if e.ga.curriculum_size]
        rows.append(
            MethodResult(
                label=label,
                method=group[0].method,
                seeds=len(group),
                run_ids=[r.mlflow_run_id for r in group],
                test_scenarios=final[0].episodes,
                reward=seed_estimate([f.mean_reward for f in final], final[0].reward_stderr),
                failure_rate=seed_estimate(
                    [f.failure_rate for f in final], final[0].failure_rate_stderr
                ),
                selected_reward=seed_estimate(
                    [f.mean_reward for f in selected], selected[0].reward_stderr
                ),
                selected_failure_rate=seed_estimate(
                    [f.failure_rate for f in selected], selected[0].failure_rate_stderr
                ),
                selected_epochs=[r.selected_epoch for r in group],
                failure_auc=seed_estimate([failure_auc(r) for r in group], 0.0),
                mean_genetic_distance=float(
                    np.mean([e.train.mean_genetic_distance for e in epochs])
                ),
                curriculum_genetic_distance=_mean(
                    [e.ga.curriculum_genetic_distance for e in searched]
                )
                or 0.0,
                curriculum_coverage=_mean([c for c in coverage if c is not None]),
                fallback_share=_mean([e.ga.fallback_share for e in searched]) or 0.0,
                bred_share=_mean([e.ga.bred_share for e in searched]) or 0.0,
                env_steps=float(np.mean([r.epochs[-1].env_steps_total for r in group])),
                stderr_over="seeds" if len(group) > 1 else "test set",
            )
        )
    return rows


def _pct(estimate: SeedEstimate) -> str:
    return f"{100 * estimate.mean:.2f} ± {100 * estimate.stderr:.2f}"


def _seeds(estimate: SeedEstimate, scale: float = 100.0) -> str:
    return " / ".join(f"{scale * v:.1f}" for v in estimate.per_seed)


def results_markdown(rows: Sequence[MethodResult], benchmark: str) -> str:
    """The paper's Table "Reward and Mean Failure Rate", for one benchmark, with every seed's
    value, the validation-selected policy and the area under the failure curve."""
    scenarios = sorted({r.test_scenarios for r in rows})
    lines = [
        f"Test set: {' / '.join(map(str, scenarios))} held-out scenarios. *final*: the last "
        "epoch's policy; *selected*: the epoch with the lowest validation failure rate "
        "(validation scenarios are apart from the test set); *AUC*: mean test failure rate "
        "over all epochs; ± is the standard error over seeds (with one seed, over the test "
        "set).",
        "",
        f"| method | seeds | final reward ({benchmark}) | final failure rate (%) | per seed "
        "| selected failure rate (%) | per seed | selected epochs | selected reward "
        "| AUC (%) | s.e. over |",
        "|---|---:|---:|---:|---|---:|---|---|---:|---:|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r.label} | {r.seeds} | {r.reward.mean:.2f} ± {r.reward.stderr:.2f} "
            f"| {_pct(r.failure_rate)} | {_seeds(r.failure_rate)} "
            f"| {_pct(r.selected_failure_rate)} | {_seeds(r.selected_failure_rate)} "
            f"| {', '.join(map(str, r.selected_epochs))} "
            f"| {r.selected_reward.mean:.2f} ± {r.selected_reward.stderr:.2f} "
            f"| {_pct(r.failure_auc)} | {r.stderr_over} |"
        )
    return "\n".join(lines) + "\n"


def ablation_markdown(rows: Sequence[MethodResult]) -> str:
    """The paper's ablation table (reward, failure rate, mean genetic distance) with what the
    curriculum looked like: coverage in training, the share the GA bred (not from a random
    population), fallback share, env steps."""
    lines = [
        "| method | reward | failure rate (%) | genetic distance (training) "
        "| genetic distance (curriculum) | curriculum coverage | bred share | fallback share "
        "| env steps (training + search) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        coverage = "—" if r.curriculum_coverage is None else f"{r.curriculum_coverage:.2f}"
        lines.append(
            f"| {r.label} | {r.reward.mean:.2f} | {100 * r.failure_rate.mean:.2f} | "
            f"{r.mean_genetic_distance:.2f} | {r.curriculum_genetic_distance:.2f} | {coverage} "
            f"| {r.bred_share:.2f} | {r.fallback_share:.2f} | {r.env_steps / 1e6:.2f} M |"
        )
    return "\n".join(lines) + "\n"


LOW_RATES = (0, 0.5, 1, 2, 5, 10, 20, 50, 100)
"""Ticks of the panel where converged policies' failure rates (a few percent) are told apart."""


def comparison_curves(
    runs: Sequence[RunSummary], labels: Sequence[str], path: Path, title: str
) -> Path:
    """Test failure rate per row (mean over seeds, ± s.e. band) against training steps, against
    all environment steps (training + search), and against training steps on a scale linear
    below 1 % and logarithmic above (where converged policies differ: 0.5 % against 2 % is
    flat on a linear 0-100 axis)."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(17, 4.2))
    for i, label in enumerate(labels):
        color, marker = method_style(i)
        group = [r for r in runs if r.label == label]
        if not group:
            continue
        n = min(len(r.epochs) for r in group)
        fail = np.array([[100 * e.evaluation.failure_rate for e in r.epochs[:n]] for r in group])
        steps = np.array([[e.env_steps_total for e in r.epochs[:n]] for r in group]).mean(0)
        trained = np.array([[e.train.total_steps for e in r.epochs[:n]] for r in group]).mean(0)
        mean = fail.mean(0)
        se = fail.std(0, ddof=1) / np.sqrt(len(group)) if len(group) > 1 else np.zeros(n)
        name = f"{label} ({len(group)} seeds)" if len(group) > 1 else label
        for ax, x in ((axes[0], trained), (axes[1], steps), (axes[2], trained)):
            ax.plot(x, mean, color=color, marker=marker, markersize=4, label=name)
            ax.fill_between(x, np.maximum(mean - se, 0), mean + se, color=color, alpha=0.2)
    axes[0].set(xlabel="training steps", ylabel="test failure rate (%)", ylim=(0, 100))
    axes[1].set(
        xlabel="environment steps (training + search, log scale)",
        ylabel="test failure rate (%)",
        xscale="log",
    )
    axes[1].set_ylim(0, 100)
    axes[2].set_yscale("symlog", linthresh=1.0, linscale=0.5)
    axes[2].set(
        xlabel="training steps",
        ylabel="test failure rate (%, log scale above 1 %)",
        ylim=(0, 100),
        yticks=LOW_RATES,
    )
    axes[2].yaxis.set_major_formatter(plt.FuncFormatter(lambda v, _: f"{v:g}"))
    for ax in (axes[0], axes[2]):
        ax.xaxis.set_major_formatter(plt.FuncFormatter(_thousands))
    axes[2].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    return save_figure(fig, axes, path, title)


_MARKERS = ("o", "s", "^", "D", "v", "P", "X")


def _thousands(value: float, _position: int) -> str:
    """Axis ticks as 50k, 1.5M: long step counts overlap otherwise."""
    if abs(value) >= 1e6:
        return f"{value / 1e6:g}M"
    return f"{value / 1e3:g}k" if abs(value) >= 1e3 else f"{value:g}"


def method_style(index: int) -> tuple[tuple[float, ...], str]:
    """A colour and marker per method index, distinct for up to 20 methods.

    The dark half of matplotlib's ``tab20`` first, then the light half, with a marker cycle
    of a different period so that no two of the first 20 methods share both.
    """
    palette = pyplot().get_cmap("tab20").colors
    order = [*range(0, 20, 2), *range(1, 20, 2)]
    return tuple(palette[order[index % 20]]), _MARKERS[index % len(_MARKERS)]
