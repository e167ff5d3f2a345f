"""The files a comparison leaves for a person to read: ``results.md`` (the paper's tables, per
seed, and the rows' differences), ``curves.png`` (failure rate against training and
environment steps, and on a log scale) and ``tsne.png`` (the curricula mapped by genetic
distance). `gcurriculum compare` and `gcurriculum report` both write them through
`write_comparison`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from experiments.comparison import (
    ablation_markdown,
    comparison_curves,
    method_results,
    results_markdown,
)
from experiments.curriculum_map import curricula_tsne
from experiments.paired import paired_markdown, paired_rows
from experiments.run_outcomes import run_outcomes_markdown
from experiments.seed_comparison import seed_markdown, seed_rows
from experiments.store import ExperimentStore
from gc_lib.results.reporting import epochs_markdown
from gc_lib.results.run_store import RunStore
from schemas import Genome
from schemas.results import MethodResult, PairedRow, RunSummary, SeedComparisonRow

TSNE_BACKGROUND = 300
"""Test scenarios drawn as the background of the tSNE map."""


@dataclass(frozen=True)
class ComparisonFiles:
    rows: list[MethodResult]
    results_md: str
    ablation_md: str
    tables_md: str
    """Title, both tables and the figures, as written to ``results.md``."""
    results: Path
    """``results.md``."""
    curves: Path
    tsne: Path | None
    paired: list[PairedRow] = field(default_factory=list)
    """Paired re-training: each (row, reference) pair, start by start."""
    over_seeds: list[SeedComparisonRow] = field(default_factory=list)
    """From scratch: each (row, reference) pair compared over seeds."""
    paired_md: str = ""
    """The paired table as written to ``results.md`` (empty without pairs)."""
    over_seeds_md: str = ""
    """The seed-level table as written to ``results.md`` (empty without it)."""


def _tsne_background(runs: Sequence[RunSummary]) -> list[Genome]:
    """Test scenarios of the first run that kept its test set (a run record copied without
    its scenario files, as docs/results keeps them, has none: the map then has no background)."""
    for run in runs:
        store = RunStore(run.run_dir)
        if store.test_set_path.exists():
            return store.read_test_set()[:TSNE_BACKGROUND]
    return []


def write_comparison(
    runs: Sequence[RunSummary],
    labels: Sequence[str],
    directory: Path,
    title: str,
    *,
    per_run_tables: bool = False,
    pairs: Sequence[tuple[str, str]] = (),
    seed_pairs: Sequence[tuple[str, str]] = (),
    note: str = "",
    seed_runs: Sequence[RunSummary] | None = None,
) -> ComparisonFiles:
    """Tabulate ``runs`` by ``labels`` and write results.md, curves.png and tsne.png; with
    (row, reference) ``pairs`` (paired re-training) the paired table too, with ``seed_pairs``
    (rows from scratch) the seed-level one; ``note`` (what the tables are short of) under the
    title. ``seed_runs``: the runs the seed-level table compares, when not all of ``runs``
    (the finished ones, when unfinished runs are tabulated with the epochs they have: their
    figures are not a final test's, and an early epoch is not a converged policy)."""
    rows = method_results(runs, labels)
    paired = paired_rows(runs, pairs)
    subset = seed_runs is not None and len(seed_runs) < len(runs)
    over_seeds = seed_rows(method_results(seed_runs, labels) if subset else rows, seed_pairs)
    benchmark = runs[0].benchmark
    store = ExperimentStore(directory)
    directory.mkdir(parents=True, exist_ok=True)
    curves = comparison_curves(runs, labels, store.curves_path, title)
    background = _tsne_background(runs)
    tsne = curricula_tsne(runs, labels, background, store.tsne_path, f"{title}: curricula (tSNE)")
    results_md = results_markdown(rows, benchmark)
    ablation_md = ablation_markdown(rows)
    paired_md = paired_markdown(paired) if paired else ""
    over_seeds_md = seed_markdown(over_seeds) if over_seeds else ""
    parts = [f"# {title}\n", *([note] if note else []), results_md]
    if paired_md:
        parts += ["## Paired differences\n", paired_md]
    if over_seeds_md:
        parts.append("## Differences over seeds\n")
        if subset:
            parts.append(
                f"Over the finished runs only ({len(seed_runs or ())} of the {len(runs)} "
                "tabulated): an unfinished run's figures are its epochs so far, on the "
                "per-epoch test set.\n"
            )
        parts.append(over_seeds_md)
    parts += ["## Ablation\n", ablation_md]
    parts += ["## Runs\n", run_outcomes_markdown(runs)]
    parts.append(
        f"![failure rate per training step and per environment step]({store.curves_path.name})\n"
    )
    if tsne is not None:
        parts.append(
            "![curricula by genetic distance (tSNE), test scenarios in grey]"
            f"({store.tsne_path.name})\n"
        )
    tables_md = "\n".join(parts)
    text = tables_md
    if per_run_tables:
        for run in runs:
            text += f"\n## {run.label}, seed {run.seed} (`{run.run_dir}`)\n\n"
            text += epochs_markdown(run.epochs)
    store.results_path.write_text(text)
    return ComparisonFiles(
        rows,
        results_md,
        ablation_md,
        tables_md,
        store.results_path,
        curves,
        tsne,
        paired,
        over_seeds,
        paired_md,
        over_seeds_md,
    )
