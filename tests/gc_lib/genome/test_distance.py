"""Levenshtein genetic distance on gene sequences and between realised scenarios."""

from __future__ import annotations

import numpy as np

from gc_lib.genome.distance import (
    consecutive_distances,
    distance_matrix,
    genetic_distance,
    mean_consecutive_distance,
)
from gc_lib.rl.scenarios import ScenarioSampler
from schemas import Genome


def _g(*genes: float) -> Genome:
    return Genome(benchmark="lunar-lander", seed=0, genes=genes)


def test_edit_distance_exact_values() -> None:
    base = _g(0.1, 0.2, 0.3, 0.4)
    assert genetic_distance(base, base) == 0
    assert genetic_distance(base, _g(0.1, 0.2, 0.35, 0.4)) == 1  # substitution
    assert genetic_distance(base, _g(0.1, 0.2, 0.4)) == 1  # deletion
    assert genetic_distance(base, _g(0.1, 0.2, 0.3, 0.4, 0.9)) == 1  # insertion
    assert genetic_distance(base, _g()) == 4
    assert genetic_distance(_g(0.1, 0.2), _g(0.2, 0.1)) == 2


def test_consecutive_and_matrix() -> None:
    genomes = [_g(0.1, 0.2), _g(0.1, 0.3), _g(0.5)]
    assert consecutive_distances(genomes) == [1, 2]
    assert mean_consecutive_distance(genomes) == 1.5
    assert mean_consecutive_distance(genomes[:1]) == 0.0
    matrix = distance_matrix(genomes)
    assert np.array_equal(matrix, np.array([[0, 1, 2], [1, 0, 2], [2, 2, 0]], dtype=float))


def test_distance_between_realised_scenarios() -> None:
    """Distance is measured on what an episode drew: the same scenario is 0 apart whatever its
    genes, genes nobody draws do not count, and one changed draw is 1."""
    sampler = ScenarioSampler("lunar-lander")
    realised = sampler.genome(11)  # the stock scenario of seed 11, one gene per draw
    empty = Genome(benchmark="lunar-lander", seed=11)  # the same scenario, no genes
    padded = realised.with_genes((*realised.genes, 0.3, 0.6, 0.9))  # three genes never drawn
    changed = list(realised.genes)
    changed[15] = 0.999  # the failed motor: the right thruster instead
    one_draw = realised.with_genes(changed)
    assert genetic_distance(sampler.realise(empty), sampler.realise(realised)) == 0
    assert genetic_distance(empty, realised) == 17  # raw genes say otherwise
    assert genetic_distance(sampler.realise(padded), sampler.realise(realised)) == 0
    assert genetic_distance(padded, realised) == 3
    assert genetic_distance(sampler.realise(one_draw), sampler.realise(realised)) == 1
    assert sampler.realise(padded) == realised
