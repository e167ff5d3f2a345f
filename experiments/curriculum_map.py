"""A map of curricula: tSNE of realised scenarios by genetic distance (the paper's Figure
"tSNE analysis on genetic distance of generated scenarios").

Each row of a comparison contributes the realised scenarios of its runs' curricula (all epochs,
all seeds, a seeded sample of at most ``per_row``); held-out test scenarios, drawn from the
benchmark's own distribution, are the grey background that shows how much of the scenario
space a curriculum covers. Distances are Levenshtein distances between realised scenarios
(`gc_lib.genome.distance.distance_matrix`), embedded with scikit-learn's ``TSNE`` on the
precomputed matrix.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from experiments.comparison import method_style
from gc_lib.genome.distance import distance_matrix
from gc_lib.results.reporting import pyplot, save_figure
from gc_lib.results.run_store import RunStore
from schemas import Genome
from schemas.results import RunSummary


def curriculum_scenarios(run: RunSummary) -> list[Genome]:
    """The realised scenarios of every committed epoch's curriculum of a run."""
    store = RunStore(run.run_dir)
    scenarios: list[Genome] = []
    for record in run.epochs:
        path = store.curriculum_path(record.epoch)
        if path.exists():
            scenarios.extend(store.read_curriculum(record.epoch).scenarios)
    return scenarios


def _sample(genomes: list[Genome], size: int, rng: np.random.Generator) -> list[Genome]:
    if len(genomes) <= size:
        return genomes
    return [genomes[i] for i in sorted(rng.choice(len(genomes), size=size, replace=False))]


def embed(genomes: Sequence[Genome], seed: int = 0) -> np.ndarray:
    """2-D tSNE coordinates of ``genomes`` by their pairwise genetic distance."""
    if len(genomes) < 3:
        raise ValueError(f"tSNE needs at least 3 scenarios, got {len(genomes)}")
    # here, not at the top: scikit-learn's import (0.2 s) is paid by the comparisons that draw
    # this map, not by every process that imports the tracking module
    from sklearn.manifold import TSNE

    tsne = TSNE(
        n_components=2,
        metric="precomputed",
        init="random",
        perplexity=min(30.0, (len(genomes) - 1) / 3),
        random_state=seed,
    )
    return tsne.fit_transform(distance_matrix(genomes))


def curricula_tsne(
    runs: Sequence[RunSummary],
    labels: Sequence[str],
    background: Sequence[Genome],
    path: Path,
    title: str,
    per_row: int = 150,
    seed: int = 0,
) -> Path | None:
    """Draw the map to ``path`` (PNG); None when no row has a curriculum."""
    rng = np.random.default_rng(seed)
    groups: list[tuple[int, str, list[Genome]]] = []
    for index, label in enumerate(labels):
        scenarios = [g for run in runs if run.label == label for g in curriculum_scenarios(run)]
        if scenarios:
            groups.append((index, label, _sample(scenarios, per_row, rng)))
    if not groups:
        return None
    back = list(background)
    points = back + [g for _, _, group in groups for g in group]
    xy = embed(points, seed)
    fig, ax = pyplot().subplots(figsize=(7.5, 6.0))
    ax.scatter(*xy[: len(back)].T, s=8, color="0.8", label=f"test scenarios ({len(back)})")
    start = len(back)
    for index, label, group in groups:
        color, marker = method_style(index)
        chunk = xy[start : start + len(group)]
        ax.scatter(*chunk.T, s=14, color=color, marker=marker, label=f"{label} ({len(group)})")
        start += len(group)
    ax.set(xticks=[], yticks=[], xlabel="tSNE 1", ylabel="tSNE 2")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    return save_figure(fig, [ax], path, title)
