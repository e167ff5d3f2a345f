"""The stress test's tables: failures and their lineages found per 1000 environment steps by
the GA and by random search, per seed and over seeds (95 % t-intervals), and their paired
difference (one seed, one shared first population; `experiments.paired.paired_difference`);
for one policy (`stress_markdown`) or several at one budget (`pooled_markdown`)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from experiments.paired import paired_difference
from experiments.seed_comparison import seed_interval
from gc_lib.results.run_store import RunStore
from schemas.results import SeedInterval
from schemas.stress import StressReport


def _interval(value: SeedInterval) -> str:
    if value.ci_low is None or value.ci_high is None:
        return f"{value.mean:.3f}"
    return f"{value.mean:.3f} [{value.ci_low:.3f}, {value.ci_high:.3f}]"


def stress_markdown(report: StressReport) -> str:
    """Per seed each searcher's distinct failures, the GA's lineages and their mean genetic
    distance, steps and rates; then, for failures and for lineages, the means over seeds and
    GA − random with its interval, Wilcoxon p and the ratio of the means."""
    by = {(s.searcher, s.seed): s for s in report.searches}
    lines = [
        f"Stress test of `{report.source}` on {report.benchmark}: {report.env_step_budget:,} "
        f"environment steps per searcher and seed, populations of {report.population_size}; "
        f"{COUNTED} *mean distance*: between two of the GA's failures (genetic distance of "
        "realised scenarios).",
        "",
        "| seed | GA failures | GA lineages | GA mean distance | GA steps | GA per 1000 steps "
        "| random failures | random steps | random per 1000 steps |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for seed in report.seeds:
        ga, rnd = by["ga", seed], by["random", seed]
        distance = "—" if ga.mean_distance is None else f"{ga.mean_distance:.1f}"
        lines.append(
            f"| {seed} | {ga.failures} | {ga.lineages} | {distance} | {ga.env_steps:,} "
            f"| {ga.per_1000_steps:.3f} | {rnd.failures} | {rnd.env_steps:,} "
            f"| {rnd.per_1000_steps:.3f} |"
        )
    lines += ["", *_SUMMARY_HEADER]
    for counted in ("failures", "lineages"):
        ga_rates, random_rates = _rates(report, counted)
        lines.append(
            f"| {counted} | {len(report.seeds)} | {_summary_cells(ga_rates, random_rates)} |"
        )
    return "\n".join(lines) + "\n"


COUNTED = (
    "*failures*: distinct failing scenarios found; *lineages*: distinct founding failures "
    "among them (a bred scenario keeps a failing parent's seed; each random failure is a "
    "lineage of its own); rates per 1000 environment steps."
)
_SUMMARY_HEADER = (
    "| counted | seeds | GA per 1000 steps [95 % CI] | random per 1000 steps [95 % CI] "
    "| GA − random [95 % CI] | Wilcoxon p | GA more / fewer | ratio |",
    "|---|---:|---:|---:|---:|---:|---:|---:|",
)


def _rates(report: StressReport, counted: str) -> tuple[list[float], list[float]]:
    """The GA's and random search's ``counted`` (failures or lineages) per 1000 steps, seed
    by seed."""
    by = {
        (s.searcher, s.seed): s.per_1000_steps
        if counted == "failures"
        else s.lineages_per_1000_steps
        for s in report.searches
    }
    return [by["ga", s] for s in report.seeds], [by["random", s] for s in report.seeds]


def _summary_cells(ga_rates: Sequence[float], random_rates: Sequence[float]) -> str:
    """Both searchers' means over seeds, GA − random paired by seed (shared first
    population), its Wilcoxon p and signs, and the ratio of the means."""
    difference = paired_difference([g - r for g, r in zip(ga_rates, random_rates, strict=True)])
    if difference.ci_low is None or difference.ci_high is None:
        shown = f"{difference.mean:+.3f}"
    else:
        shown = f"{difference.mean:+.3f} [{difference.ci_low:+.3f}, {difference.ci_high:+.3f}]"
    mean_random = sum(random_rates) / len(random_rates)
    ratio = f"{sum(ga_rates) / len(ga_rates) / mean_random:.2f}" if mean_random else "—"
    return (
        f"{_interval(seed_interval(ga_rates))} | {_interval(seed_interval(random_rates))} "
        f"| {shown} | {difference.wilcoxon_p:.3g} | {difference.more} / {difference.fewer} "
        f"| {ratio}"
    )


def pooled_markdown(labelled: Sequence[tuple[str, StressReport]]) -> str:
    """Stress tests of several policies at one budget: a row per policy over its seeds, then
    (of two or more) every policy's seeds pooled, each (policy, seed) one GA − random pair.
    ValueError when the tests differ in benchmark, budget or population, or there are none.

    Args:
        labelled: each test with the label its row shows.
    """
    if not labelled:
        raise ValueError("no stress test to tabulate")
    first = labelled[0][1]
    setting = (first.benchmark, first.env_step_budget, first.population_size)
    for label, report in labelled:
        if (report.benchmark, report.env_step_budget, report.population_size) != setting:
            raise ValueError(
                f"{label}: {report.benchmark}, {report.env_step_budget} steps, populations of "
                f"{report.population_size}; the first test: {setting[0]}, {setting[1]} steps, "
                f"populations of {setting[2]}"
            )
    lines = [
        f"Stress tests on {first.benchmark}: {first.env_step_budget:,} environment steps per "
        f"searcher and seed, populations of {first.population_size}; per policy its seeds "
        "(then, of several, all of them), each policy's seed one GA − random pair (both "
        f"searchers draw the same first population); *found*: summed over seeds. {COUNTED}",
        "",
        "| policy | counted | seeds | GA found | random found | GA per 1000 steps [95 % CI] "
        "| random per 1000 steps [95 % CI] | GA − random [95 % CI] | Wilcoxon p "
        "| GA more / fewer | ratio |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    rows = [*((label, [report]) for label, report in labelled)]
    if len(labelled) > 1:
        rows.append((f"all {len(labelled)} policies", [report for _, report in labelled]))
    for label, reports in rows:
        for counted in ("failures", "lineages"):
            ga_rates: list[float] = []
            random_rates: list[float] = []
            found = {"ga": 0, "random": 0}
            for report in reports:
                ga, rnd = _rates(report, counted)
                ga_rates += ga
                random_rates += rnd
                for search in report.searches:
                    found[search.searcher] += getattr(search, counted)
            lines.append(
                f"| {label} | {counted} | {len(ga_rates)} | {found['ga']} | {found['random']} "
                f"| {_summary_cells(ga_rates, random_rates)} |"
            )
    return "\n".join(lines) + "\n"


def record_label(source: Path) -> str:
    """A stress-tested record's row label: its run, the epoch of the policy tested (the
    validation-selected one), and how often that policy failed its final test, when known."""
    store = RunStore(source)
    if not store.exists():
        return source.name
    manifest = store.read_manifest()
    label = f"{source.name}, epoch {manifest.selected_epoch}"
    final = manifest.final_test
    if final is None:
        return label
    rate = 100 * final.selected.failure_rate
    return f"{label} ({rate:.2f} % of {final.selected.episodes} final scenarios)"


def folder_markdown(folder: Path, root: Path) -> str:
    """`pooled_markdown` of every ``folder/*/stress.json``, in name order, each labelled by
    `record_label` of its source (a path relative to ``root``), or by its model URI."""
    labelled = []
    for path in sorted(folder.glob("*/stress.json")):
        report = StressReport.model_validate_json(path.read_text())
        uri = ":/" in report.source
        labelled.append((report.source if uri else record_label(root / report.source), report))
    return pooled_markdown(labelled)
