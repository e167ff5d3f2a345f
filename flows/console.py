"""What the command line prints: result tables of a run, an evaluation and a replay (rich)."""

from __future__ import annotations

import sys

from rich.box import SIMPLE
from rich.console import Console
from rich.table import Table

from schemas import Genome
from schemas import metrics as M
from schemas.results import EvaluationResult, RunSummary

# Piped or logged output is not wrapped at 80 columns: the result table stays one line a row.
out = Console(width=None if sys.stdout.isatty() else 120)
err = Console(stderr=True, width=None if sys.stderr.isatty() else 200)


def _pct(p: float, se: float) -> str:
    return f"{100 * p:.1f}±{100 * se:.1f}"


def summary_table(summary: RunSummary) -> Table:
    """One row per epoch: test (and validation) failures, reward, curriculum (its coverage in
    training and the share the GA bred), GA, steps, and the epoch's wall seconds (since the
    epoch before's commit; older records: its phases' seconds summed)."""
    table = Table(title=f"{summary.experiment_name} · run {summary.mlflow_run_id}", box=SIMPLE)
    columns = ("epoch", "fail %", "valid %", "reward", "curric", "cover", "bred", "GA it", "dist")
    for column in (*columns, "steps", "sec"):
        table.add_column(column, justify="right", no_wrap=True)
    selected = summary.selected_epoch if summary.epochs else None
    for record in summary.epochs:
        m = record.metrics()
        validation = record.validation
        coverage = record.train.curriculum_coverage
        table.add_row(
            f"{record.epoch}{'*' if record.epoch == selected else ''}",
            _pct(m[M.FAILURE_RATE], m[M.FAILURE_RATE_STDERR]),
            "—" if validation is None else f"{100 * validation.failure_rate:.1f}",
            f"{m[M.REWARD]:.1f}±{m[M.REWARD_STDERR]:.1f}",
            f"{m[M.CURRICULUM_SIZE]:.0f}",
            "—" if coverage is None else f"{coverage:.2f}",
            f"{m[M.BRED_SHARE]:.2f}",
            f"{m[M.ITERATIONS]:.0f}",
            f"{m[M.TRAIN_DISTANCE]:.2f}",
            f"{m[M.ENV_STEPS_TOTAL]:.0f}",
            f"{m.get(M.WALL_SECONDS, m[M.EPOCH_SECONDS]):.0f}",
        )
    return table


def _evaluation_line(name: str, result: EvaluationResult) -> str:
    return (
        f"{name}: test failure rate {100 * result.failure_rate:.2f}% ± "
        f"{100 * result.failure_rate_stderr:.2f}% (Wilson 95%: "
        f"{100 * result.failure_rate_ci_low:.1f}–{100 * result.failure_rate_ci_high:.1f}%), "
        f"reward {result.mean_reward:.1f} ± {result.reward_stderr:.1f} "
        f"over {result.episodes} held-out scenarios"
    )


def print_summary(summary: RunSummary) -> None:
    """The epochs table, then the final and the selected (registered) policy's results."""
    out.print(summary_table(summary))
    if summary.final_test is not None:
        test = summary.final_test
        out.print(_evaluation_line("final policy", test.final), highlight=False)
        out.print(
            _evaluation_line(f"selected policy (epoch {test.selected_epoch}*)", test.selected),
            highlight=False,
        )
    else:
        out.print(_evaluation_line("final policy", summary.final), highlight=False)
        out.print(f"selected epoch {summary.selected_epoch}* (lowest validation failure rate)")
    out.print(f"run directory   {summary.run_dir}", highlight=False)
    out.print(f"MLflow run id   {summary.mlflow_run_id}", highlight=False)
    if summary.model_uri:
        out.print(f"registered model {summary.model_uri} (the selected policy)", highlight=False)


def evaluation_table(result: EvaluationResult, benchmark: str, steps: int) -> Table:
    table = Table(title=f"{benchmark}: {result.episodes} held-out scenarios, budget {steps} steps")
    table.add_column("metric")
    table.add_column("value", justify="right")
    table.add_row(
        "failure rate",
        f"{100 * result.failure_rate:.2f}% ± {100 * result.failure_rate_stderr:.2f}%",
    )
    table.add_row(
        "Wilson 95% interval",
        f"{100 * result.failure_rate_ci_low:.1f}–{100 * result.failure_rate_ci_high:.1f}%",
    )
    table.add_row("mean reward", f"{result.mean_reward:.1f} ± {result.reward_stderr:.1f}")
    table.add_row("mean episode length", f"{result.mean_episode_length:.0f}")
    for outcome, count in result.outcomes.items():
        table.add_row(f"outcome: {outcome}", str(count))
    return table


def replay_table(
    genome: Genome,
    outcome: str,
    failed: bool,
    reward: float,
    length: int,
    genes_used: int,
    scenario: dict[str, object],
) -> Table:
    table = Table(title=f"{genome.benchmark} · seed {genome.seed} · {len(genome.genes)} genes")
    table.add_column("field")
    table.add_column("value", justify="right")
    table.add_row("outcome", outcome)
    table.add_row("failure", str(failed))
    table.add_row("reward", f"{reward:.2f}")
    table.add_row("steps", str(length))
    table.add_row("genes used", f"{genes_used} of {len(genome.genes)} (rest from seed)")
    for key, value in scenario.items():
        table.add_row(key, f"{value:.3f}" if isinstance(value, float) else str(value))
    return table
