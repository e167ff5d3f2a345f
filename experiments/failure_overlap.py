"""Which test scenarios a run's policies fail, epoch after epoch and run against run: are the
failures systematic (the same scenarios, which a curriculum of found failures can target) or
transient (a different handful each epoch, which it cannot)?

Every epoch's policy of a run is scored on the same held-out test set, and the run directory
(or its kept record) lists the indices it failed (``epochs/NNNN/test_failures.json``). From
those lists: how many of all the policies fail each scenario (a scenario that nearly all fail
is likely unsolvable: a floor no method lowers), how often a failure persists into the next
epoch against how often any scenario fails there (*persistence* and its *lift*), and how often
a scenario one run's last policy fails is failed by another run's (the same for scenarios as
such, apart from any one lineage). For the runs whose method searches with the GA, beside it:
how much more often the GA's bred generations fail the frozen policy than its first, random
population (whether the frozen policy's failures are heritable in the genes, so that the GA
finds them). `gcurriculum failures RUN_DIR...` prints it all.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gc_lib.results.run_store import RunDirError, RunStore
from schemas.results import SearchStats

FLOOR_SHARE = 0.9
"""A scenario failed by at least this share of all policies counts as the floor."""


@dataclass(frozen=True)
class RunFailures:
    """One run's failed test scenarios per epoch."""

    label: str
    seed: int
    scenarios: int
    """Size of the per-epoch test set."""
    by_epoch: dict[int, frozenset[int]]
    searches: dict[int, SearchStats] = field(default_factory=dict)
    """The GA's statistics of each epoch it searched more than one generation."""
    method: str = ""
    """The run's training method (its config's)."""

    def since(self, epoch: int) -> RunFailures:
        """The same run from ``epoch`` on (its earlier, unconverged epochs left out)."""
        return RunFailures(
            self.label,
            self.seed,
            self.scenarios,
            {e: f for e, f in self.by_epoch.items() if e >= epoch},
            {e: s for e, s in self.searches.items() if e >= epoch},
            self.method,
        )


def run_failures(run_dir: Path) -> RunFailures:
    """The failure lists of a run (or record), checked against its manifest: every committed
    epoch must have one, as long as the epoch's failure count (`RunDirError` otherwise)."""
    store = RunStore(run_dir)
    manifest = store.read_manifest()
    by_epoch: dict[int, frozenset[int]] = {}
    for record in manifest.epochs:
        path = store.test_failures_path(record.epoch)
        if not path.exists():
            raise RunDirError(f"run_dir: {path} does not exist")
        failed = frozenset(store.read_test_failures(record.epoch))
        if len(failed) != record.evaluation.failures:
            raise RunDirError(
                f"run_dir: {path} lists {len(failed)} failures, the manifest's epoch "
                f"{record.epoch} {record.evaluation.failures}"
            )
        by_epoch[record.epoch] = failed
    scenarios = {r.evaluation.episodes for r in manifest.epochs}
    if len(scenarios) != 1:
        raise RunDirError(f"run_dir: {run_dir}: epochs scored on test sets of sizes {scenarios}")
    searched = {r.epoch: r.ga for r in manifest.epochs if len(r.ga.population_failure_rates) > 1}
    config = manifest.config
    return RunFailures(config.name, config.seed, scenarios.pop(), by_epoch, searched, config.method)


def scenario_counts(runs: Iterable[RunFailures]) -> tuple[Counter[int], int]:
    """How many policies (run × epoch) fail each scenario, and how many policies there are."""
    counts: Counter[int] = Counter()
    policies = 0
    for run in runs:
        for failed in run.by_epoch.values():
            counts.update(failed)
            policies += 1
    return counts, policies


def floor(runs: Sequence[RunFailures], share: float = FLOOR_SHARE) -> frozenset[int]:
    """The scenarios failed by at least ``share`` of all policies."""
    return _floor(*scenario_counts(runs), share)


def _floor(counts: Counter[int], policies: int, share: float) -> frozenset[int]:
    return frozenset(i for i, n in counts.items() if n >= share * policies)


@dataclass(frozen=True)
class Persistence:
    """Failures carried from one epoch to the next, over a row's runs."""

    failed: int
    """Failures at epochs with a next epoch."""
    kept: int
    """Of those, failed again at the next epoch."""
    next_failed: int
    """Failures at the next epochs, of any scenario."""
    next_scored: int
    """Scenarios scored at the next epochs."""

    @property
    def conditional(self) -> float:
        return self.kept / self.failed if self.failed else 0.0

    @property
    def marginal(self) -> float:
        return self.next_failed / self.next_scored if self.next_scored else 0.0

    @property
    def lift(self) -> float:
        return self.conditional / self.marginal if self.marginal else 0.0


def persistence(runs: Iterable[RunFailures], without: frozenset[int] = frozenset()) -> Persistence:
    """Epoch-to-epoch persistence of the runs' failures, scenarios in ``without`` left out."""
    failed = kept = next_failed = next_scored = 0
    for run in runs:
        for epoch, now in run.by_epoch.items():
            after = run.by_epoch.get(epoch + 1)
            if after is None:
                continue
            now, after = now - without, after - without
            failed += len(now)
            kept += len(now & after)
            next_failed += len(after)
            next_scored += run.scenarios - len(without)
    return Persistence(failed, kept, next_failed, next_scored)


def across_runs(runs: Sequence[RunFailures], without: frozenset[int] = frozenset()) -> Persistence:
    """The same for the runs' last policies, run against every other run: a failure of one
    run's last policy, how often another run's last policy fails that scenario too."""
    last = [run.by_epoch[max(run.by_epoch)] - without for run in runs]
    failed = kept = next_failed = next_scored = 0
    for i, mine in enumerate(last):
        for j, theirs in enumerate(last):
            if i == j:
                continue
            failed += len(mine)
            kept += len(mine & theirs)
            next_failed += len(theirs)
            next_scored += runs[j].scenarios - len(without)
    return Persistence(failed, kept, next_failed, next_scored)


def overlap_markdown(
    runs: Sequence[RunFailures], describe: Callable[[int], str] | None = None
) -> str:
    """The floor, the most failed scenarios per row (with what they are, if ``describe`` says
    it of a test-set index), and per row the persistence of failures and their overlap across
    runs."""
    counts, policies = scenario_counts(runs)
    low = _floor(counts, policies, FLOOR_SHARE)
    total = sum(counts.values())
    on_floor = sum(counts[i] for i in low)
    sizes = sorted({r.scenarios for r in runs})
    lines = [
        f"{len(runs)} runs, {policies} policies (run × epoch), each on the same "
        f"{' / '.join(map(str, sizes))} test scenarios; {total} failures.",
        "",
        f"- Failed by at least {100 * FLOOR_SHARE:.0f} % of the policies (the floor): "
        f"{len(low)} scenario(s) ({', '.join(map(str, sorted(low))) or 'none'}), "
        f"{100 * on_floor / total if total else 0:.1f} % of all failures.",
        "- Most failed scenarios (index, share of the policies failing it"
        f"{', what it is' if describe else ''}):",
        *_most_failed(runs, describe),
        "",
        "Without the floor: a failure at one epoch, failed again at the next epoch of the same "
        "run (*persistence*), against the rate at which any scenario fails at those epochs; "
        "and a failure of a run's last policy, failed by another run's last policy too (*across "
        "runs*), against that other run's rate. *Lift*: the first over the second (1: no more "
        "than chance).",
        "",
        "| row | runs | persistence | rate | lift | across runs | rate | lift |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    rows = list(dict.fromkeys(r.label for r in runs))
    for label in [*rows, *(["all"] if len(rows) > 1 else [])]:
        group = [r for r in runs if label in ("all", r.label)]
        cells = [_cells(persistence(group, low))]
        cells.append(_cells(across_runs(group, low)) if len(group) > 1 else "— | — | —")
        lines.append(f"| {label} | {len(group)} | {' | '.join(cells)} |")
    return "\n".join(lines) + "\n" + _search_markdown(runs, rows)


def _most_failed(runs: Sequence[RunFailures], describe: Callable[[int], str] | None) -> list[str]:
    """A line per row (and all rows) with its six most failed scenarios (ties: lower index
    first)."""
    rows = list(dict.fromkeys(r.label for r in runs))
    lines = []
    for label in [*rows, *(["all"] if len(rows) > 1 else [])]:
        counts, policies = scenario_counts(r for r in runs if label in ("all", r.label))
        cells = []
        for index, n in sorted(counts.items(), key=lambda kv: (-kv[1], kv[0]))[:6]:
            what = describe(index) if describe else ""
            cells.append(f"{index} ({100 * n / policies:.0f} %{f'; {what}' if what else ''})")
        lines.append(f"  - {label} ({policies} policies): {', '.join(cells) or 'none'}")
    return lines


def _search_markdown(runs: Sequence[RunFailures], rows: Sequence[str]) -> str:
    """Per row that searched with the GA: its first population's failure rate against its bred
    generations' (both against the frozen policy of the epoch before)."""
    lines = []
    for label in rows:
        epochs = [g for r in runs if r.label == label for g in r.searches.values()]
        if not epochs:
            continue
        first = np.array([g.population_failure_rates[0] for g in epochs])
        later = np.array([np.mean(g.population_failure_rates[1:]) for g in epochs])
        ratio = f"{later.mean() / first.mean():.1f}" if first.mean() else "—"
        lines.append(
            f"| {label} | {len(epochs)} | {np.mean([g.bred_share for g in epochs]):.2f} "
            f"| {100 * first.mean():.1f} % ({100 * first.min():.0f}-{100 * first.max():.0f}) "
            f"| {100 * later.mean():.1f} % ({100 * later.min():.0f}-{100 * later.max():.0f}) "
            f"| {ratio} |"
        )
    if not lines:
        return ""
    head = [
        "",
        "The search against the frozen policy: the failure rate of its first population (random "
        "scenarios) and of its later generations, mean over the epochs it searched more than one "
        "generation (range per epoch, %); *bred share*: of the curriculum, the share bred by "
        "crossover or mutation; *ratio*: later over first (above 1 with bred generations: the "
        "frozen policy's failures are heritable in the genes and the GA finds them).",
        "",
        "| row | epochs | bred share | first population | later generations | ratio |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    return "\n".join(head + lines) + "\n"


def _cells(counts: Persistence) -> str:
    """Share kept (of how many), the rate, the lift; dashes where nothing failed."""
    if not counts.failed:
        return f"— (0 / 0) | {100 * counts.marginal:.1f} % | —"
    return (
        f"{100 * counts.conditional:.1f} % ({counts.kept} / {counts.failed}) "
        f"| {100 * counts.marginal:.1f} % | {counts.lift:.1f}"
    )
