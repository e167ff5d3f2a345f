"""Crossover, mutation and parent selection: lengths, validity, determinism, length bias."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest
from scipy import stats

from gc_lib.ga.operators import (
    crossover,
    mutate,
    next_population,
    parent_weights,
    select_parents,
)
from schemas import Genome


def _genome(length: int, seed: int = 0, offset: float = 0.0) -> Genome:
    genes = tuple((offset + i / 1000) % 1 for i in range(length))
    return Genome(benchmark="lunar-lander", seed=seed, genes=genes)


@pytest.mark.parametrize(("len_a", "len_b"), [(17, 17), (0, 9), (3, 40), (0, 0)])
def test_crossover_conserves_genes_and_changes_lengths(len_a: int, len_b: int) -> None:
    a, b = _genome(len_a, seed=1), _genome(len_b, seed=2, offset=0.5)
    rng = np.random.default_rng(0)
    lengths = set()
    for _ in range(200):
        child_a, child_b = crossover(a, b, rng)
        assert isinstance(child_a, Genome) and isinstance(child_b, Genome)  # validated
        assert Counter(child_a.genes + child_b.genes) == Counter(a.genes + b.genes)
        assert len(child_a) + len(child_b) == len_a + len_b
        assert (child_a.seed, child_b.seed) == (1, 2)
        lengths.add(len(child_a))
    if len_a + len_b > 1:
        assert len(lengths) > 1  # offspring lengths vary


def test_crossover_is_deterministic_given_the_rng() -> None:
    a, b = _genome(20, seed=1), _genome(13, seed=2, offset=0.3)
    first = [crossover(a, b, np.random.default_rng(5)) for _ in range(3)]
    second = [crossover(a, b, np.random.default_rng(5)) for _ in range(3)]
    assert first == second


def test_crossover_refuses_mixed_benchmarks() -> None:
    a = _genome(3)
    b = Genome.model_construct(benchmark="bipedal", seed=0, genes=(0.1,))
    with pytest.raises(ValueError, match="cannot cross"):
        crossover(a, b, np.random.default_rng(0))


def test_mutation_keeps_seed_and_mixes_in_fresh_genes() -> None:
    original, fresh = _genome(17, seed=4), _genome(17, seed=8, offset=0.5)
    rng = np.random.default_rng(1)
    children = [mutate(original, fresh, rng) for _ in range(100)]
    assert all(child.seed == 4 for child in children)
    assert any(set(child.genes) & set(fresh.genes) for child in children)
    assert all(set(child.genes) <= set(original.genes) | set(fresh.genes) for child in children)


def test_parent_weights_exact_values() -> None:
    assert np.allclose(parent_weights([5, 6, 8], "shorter"), np.array([1, 1 / 2, 1 / 4]) / 1.75)
    assert np.allclose(
        parent_weights([5, 6, 8], "literal"), np.array([1 / 4, 1 / 3, 1]) / (19 / 12)
    )
    assert np.allclose(parent_weights([5, 6, 8], "uniform"), np.ones(3) / 3)
    with pytest.raises(ValueError, match="at least one"):
        parent_weights([], "shorter")


@pytest.mark.parametrize("rule", ["shorter", "literal"])
def test_selection_frequencies_match_the_weights(rule: str) -> None:
    """Draw 20 000 parents from genomes of lengths 4, 8, 16: a chi-square test on the counts."""
    parents = [_genome(4, seed=0), _genome(8, seed=1), _genome(16, seed=2)]
    rng = np.random.default_rng(3)
    counts = Counter()
    for _ in range(10_000):
        for parent in select_parents(parents, rng, rule):
            counts[len(parent)] += 1
    observed = np.array([counts[4], counts[8], counts[16]])
    expected = parent_weights([4, 8, 16], rule) * observed.sum()
    assert stats.chisquare(observed, expected).pvalue > 1e-3
    if rule == "shorter":
        assert observed[0] > observed[1] > observed[2]  # the paper's text: shorter preferred
    else:
        assert observed[0] < observed[1] < observed[2]  # the printed equation: longer preferred


def test_next_population_size_and_mutation_rate() -> None:
    failures = [_genome(17, seed=s, offset=s / 10) for s in range(5)]
    rng = np.random.default_rng(0)
    fresh = _genome(17, seed=99, offset=0.77)
    for size in (1, 7, 100):
        population = next_population(failures, size, rng, lambda: fresh, mutation_prob=0.1)
        assert len(population) == size
    parents = {g.genes for g in failures}
    big = next_population(failures, 5000, rng, lambda: fresh, mutation_prob=0.1)
    crossed = [g for g in big if g.genes not in parents]
    mutated = sum(bool(set(g.genes) & set(fresh.genes)) for g in big)
    # a mutation can take an empty section of the fresh genome, so mutated <= 10 % of 5000
    assert 300 < mutated <= 560 and len(crossed) > 4000
    unmutated = next_population(failures, 50, rng, lambda: fresh, use_mutation=False)
    assert not any(set(g.genes) & set(fresh.genes) for g in unmutated)


def test_no_crossover_breeds_single_parent_mutants() -> None:
    failures = [_genome(17, seed=s, offset=s / 10) for s in range(5)]
    fresh = _genome(17, seed=99, offset=0.77)
    population = next_population(
        failures, 400, np.random.default_rng(1), lambda: fresh, use_crossover=False
    )
    parent_genes = [set(g.genes) for g in failures]
    for child in population:
        own = set(child.genes) - set(fresh.genes)
        assert sum(own <= genes for genes in parent_genes) >= 1  # genes of ONE parent + fresh
    assert sum(bool(set(c.genes) & set(fresh.genes)) for c in population) > 250


def test_next_population_without_failures_is_random() -> None:
    fresh = [_genome(17, seed=s) for s in range(3)]
    it = iter(fresh)
    assert next_population([], 3, np.random.default_rng(0), lambda: next(it)) == fresh
