"""Genetic operators of Genetic Curriculum: parent selection, section-swap crossover, mutation.

Paper, section "Approach": parents are drawn only among failing scenarios, shorter encodings
more likely; a crossover swaps a random section of one parent with a random section of the
other, giving two offspring whose lengths can grow or shrink; a mutation is a crossover with a
freshly random genome.

Parent selection weights. The printed equation is ``p(psi) = 1 / (max L - L(psi) + 1)`` for a
failing ``psi``. Read literally it gives the LONGEST failure weight 1 and shorter ones less, the
opposite of the text ("the probability of a scenario being chosen as a parent ... is higher if
the scenario's encoding is shorter"). ``"shorter"`` (the default) implements the text's intent
with the mirrored formula ``1 / (L(psi) - min L + 1)``; ``"literal"`` is the printed formula;
``"uniform"`` ignores length.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Literal

import numpy as np

from schemas import Genome

ParentSelection = Literal["shorter", "literal", "uniform"]


def parent_weights(lengths: Sequence[int], rule: ParentSelection = "shorter") -> np.ndarray:
    """Selection probabilities (summing to 1) for failing genomes of the given lengths.

    Args:
        lengths: the failing genomes' lengths (not empty: ValueError).
        rule: ``"shorter"``, ``"literal"`` or ``"uniform"`` (see the module docstring).
    """
    lengths_arr = np.asarray(lengths, dtype=np.float64)
    if lengths_arr.size == 0:
        raise ValueError("parent selection needs at least one failing genome")
    if rule == "shorter":
        weights = 1.0 / (lengths_arr - lengths_arr.min() + 1.0)
    elif rule == "literal":
        weights = 1.0 / (lengths_arr.max() - lengths_arr + 1.0)
    elif rule == "uniform":
        weights = np.ones_like(lengths_arr)
    else:
        raise ValueError(f"unknown parent selection rule {rule!r}")
    return weights / weights.sum()


def select_parents(
    parents: Sequence[Genome], rng: np.random.Generator, rule: ParentSelection = "shorter"
) -> tuple[Genome, Genome]:
    """Two parents drawn (with replacement) by `parent_weights`.

    Args:
        parents: the failing genomes (not empty).
        rng: the draw's random stream.
        rule: the selection rule of `parent_weights`.
    """
    p = parent_weights([len(g) for g in parents], rule)
    i, j = rng.choice(len(parents), size=2, p=p)
    return parents[int(i)], parents[int(j)]


def _section(length: int, rng: np.random.Generator) -> tuple[int, int]:
    """A random section ``[start, end)`` of a sequence of ``length`` (possibly empty)."""
    a, b = sorted(int(x) for x in rng.integers(0, length + 1, size=2))
    return a, b


def crossover(a: Genome, b: Genome, rng: np.random.Generator) -> tuple[Genome, Genome]:
    """Swap a random section of ``a`` with a random section of ``b``.

    ``a[:i] + b[k:l] + a[j:]`` and ``b[:k] + a[i:j] + b[l:]``: the genes are conserved (the
    offspring hold exactly the parents' genes between them) while each offspring's length
    changes by the difference of the section lengths. Each offspring keeps the seed of the
    parent whose outer parts it keeps.

    Args:
        a: one parent.
        b: the other (of the same benchmark: ValueError otherwise).
        rng: draws the two sections.
    """
    if a.benchmark != b.benchmark:
        raise ValueError(f"cannot cross {a.benchmark!r} with {b.benchmark!r}")
    i, j = _section(len(a.genes), rng)
    k, m = _section(len(b.genes), rng)
    child_a = a.with_genes(a.genes[:i] + b.genes[k:m] + a.genes[j:])
    child_b = b.with_genes(b.genes[:k] + a.genes[i:j] + b.genes[m:])
    return child_a, child_b


def mutate(genome: Genome, random_genome: Genome, rng: np.random.Generator) -> Genome:
    """Crossover with a freshly random genome, keeping the offspring built on ``genome``.

    Args:
        genome: the genome to mutate.
        random_genome: a freshly random genome of the same benchmark.
        rng: draws the two sections.
    """
    return crossover(genome, random_genome, rng)[0]


def next_population(
    failures: Sequence[Genome],
    size: int,
    rng: np.random.Generator,
    random_genome: Callable[[], Genome],
    *,
    mutation_prob: float = 0.1,
    use_crossover: bool = True,
    use_mutation: bool = True,
    rule: ParentSelection = "shorter",
) -> list[Genome]:
    """The next GA population from the failures of the current one (paper, Algorithm 1).

    Offspring are bred from failing parents until the population holds ``size`` genomes
    (crossover: two offspring per pair of parents). Without crossover (the NoCrossover
    ablation) every offspring is a mutant of one selected parent — "mutation only creates one
    offspring from one parent" — since unmutated copies would only re-find the same failures.
    Then every member mutates with probability ``mutation_prob`` (if mutation is on). With no
    failures to breed from, the population is drawn afresh at random.

    Args:
        failures: the current population's failing genomes (empty: a random population).
        size: the population's size (ValueError below 1).
        rng: the breeding's random stream.
        random_genome: draws a fresh random genome (mutations, an empty ``failures``).
        mutation_prob: the chance that a member mutates.
        use_crossover: False: the NoCrossover ablation.
        use_mutation: False: no mutation (the NoMutation ablation; without crossover offspring are
            still mutants).
        rule: the parent selection rule (`parent_weights`).
    """
    if size < 1:
        raise ValueError(f"population size must be >= 1, got {size}")
    if not failures:
        return [random_genome() for _ in range(size)]
    population: list[Genome] = []
    while len(population) < size:
        a, b = select_parents(failures, rng, rule)
        if use_crossover:
            population.extend(crossover(a, b, rng))
        else:
            population.append(mutate(a, random_genome(), rng))
    population = population[:size]
    if use_mutation:
        for idx in range(len(population)):
            if rng.random() < mutation_prob:
                population[idx] = mutate(population[idx], random_genome(), rng)
    return population
