"""Genetic distance: Levenshtein distance between realised scenarios (paper, "Ablation Study").

"The minimum number of variables that have to be changed, added, and deleted to convert the
previous example to the new example." The sequences compared are *realised* scenarios — every
draw an episode made, fallback draws included, genes it never used dropped
(`EpisodeResult.realised`, `Curriculum.realised`, `ScenarioSampler.realise`) — so two genomes
that realise the same scenario are at distance 0, and a difference in genes nobody drew does
not count. Genes are compared exactly: genes copied by crossover are identical floats, fresh
ones differ with probability 1.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np
from rapidfuzz.distance import Levenshtein
from rapidfuzz.process import cdist

from schemas import Genome


def gene_distance(a: Sequence[float], b: Sequence[float]) -> int:
    """Edit distance between two gene sequences.

    Args:
        a: one gene sequence.
        b: the other.
    """
    return int(Levenshtein.distance(a, b))


def genetic_distance(a: Genome, b: Genome) -> int:
    """Edit distance between the genes of ``a`` and ``b`` (pass realised scenarios).

    Args:
        a: one genome (a realised scenario).
        b: the other.
    """
    return gene_distance(a.genes, b.genes)


def consecutive_distances(genomes: Sequence[Genome]) -> list[int]:
    """Distance of each genome to the one before it, in order (``len - 1`` values).

    Args:
        genomes: the genomes in order (realised scenarios).
    """
    return [genetic_distance(prev, cur) for prev, cur in itertools.pairwise(genomes)]


def mean_consecutive_distance(genomes: Sequence[Genome]) -> float:
    """Mean distance between consecutive genomes; 0.0 for fewer than two.

    Args:
        genomes: the genomes in order (realised scenarios).
    """
    distances = consecutive_distances(genomes)
    return float(np.mean(distances)) if distances else 0.0


def distance_matrix(genomes: Sequence[Genome]) -> np.ndarray:
    """Symmetric matrix of pairwise distances (for tSNE with ``metric="precomputed"``).

    Args:
        genomes: the genomes (realised scenarios), one row and column each, in order.
    """
    sequences = [g.genes for g in genomes]
    return cdist(sequences, sequences, scorer=Levenshtein.distance, dtype=np.int64).astype(
        np.float64
    )
