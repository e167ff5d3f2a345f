"""The stress test's table: failures found per 1000 environment steps by the GA and by random
search, per seed and over seeds (95 % t-intervals), and their paired difference (one seed, one
shared first population; `experiments.paired.paired_difference`)."""

from __future__ import annotations

from experiments.paired import paired_difference
from experiments.seed_comparison import seed_interval
from schemas.results import SeedInterval
from schemas.stress import StressReport


def _interval(value: SeedInterval) -> str:
    if value.ci_low is None or value.ci_high is None:
        return f"{value.mean:.2f}"
    return f"{value.mean:.2f} [{value.ci_low:.2f}, {value.ci_high:.2f}]"


def stress_markdown(report: StressReport) -> str:
    """Per seed each searcher's distinct failures, steps and rate; then the means over seeds
    and GA − random with its interval, Wilcoxon p and the ratio of the means."""
    by = {(s.searcher, s.seed): s for s in report.searches}
    lines = [
        f"Stress test of `{report.source}` on {report.benchmark}: {report.env_step_budget:,} "
        f"environment steps per searcher and seed, populations of {report.population_size}; "
        "*failures*: distinct failing scenarios found; *per 1000 steps*: failures per 1000 "
        "environment steps.",
        "",
        "| seed | GA failures | GA steps | GA per 1000 steps | random failures | random steps "
        "| random per 1000 steps |",
        "|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for seed in report.seeds:
        ga, rnd = by["ga", seed], by["random", seed]
        lines.append(
            f"| {seed} | {ga.failures} | {ga.env_steps:,} | {ga.per_1000_steps:.2f} "
            f"| {rnd.failures} | {rnd.env_steps:,} | {rnd.per_1000_steps:.2f} |"
        )
    ga_rates = [by["ga", s].per_1000_steps for s in report.seeds]
    random_rates = [by["random", s].per_1000_steps for s in report.seeds]
    difference = paired_difference([g - r for g, r in zip(ga_rates, random_rates, strict=True)])
    if difference.ci_low is None or difference.ci_high is None:
        shown = f"{difference.mean:+.2f}"
    else:
        shown = f"{difference.mean:+.2f} [{difference.ci_low:+.2f}, {difference.ci_high:+.2f}]"
    mean_random = sum(random_rates) / len(random_rates)
    ratio = f"{sum(ga_rates) / len(ga_rates) / mean_random:.2f}" if mean_random else "—"
    lines += [
        "",
        "| seeds | GA per 1000 steps [95 % CI] | random per 1000 steps [95 % CI] "
        "| GA − random [95 % CI] | Wilcoxon p | GA more / fewer | ratio |",
        "|---:|---:|---:|---:|---:|---:|---:|",
        f"| {len(report.seeds)} | {_interval(seed_interval(ga_rates))} "
        f"| {_interval(seed_interval(random_rates))} | {shown} | {difference.wilcoxon_p:.3g} "
        f"| {difference.more} / {difference.fewer} | {ratio} |",
    ]
    return "\n".join(lines) + "\n"
