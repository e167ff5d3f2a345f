"""The method table: each GA method's switches do what its name says, through
the method objects as the pipeline calls them (a swapped switch fails here)."""

from __future__ import annotations

import numpy as np
import pytest

from gc_lib.benchmarks.row_policy import row_by_row
from gc_lib.genome.seeding import stream
from gc_lib.methods.registry import get_method
from gc_lib.rl.interface import CurriculumRequest
from gc_lib.rl.rollout import RolloutPool
from gc_lib.rl.scenarios import ScenarioSampler
from schemas.presets import build_config
from tests.conftest import heuristic_policy

POPULATION = 50
ITERATIONS = 3


@row_by_row
def weak_lander(observations: np.ndarray) -> np.ndarray:
    """gymnasium's heuristic lander at 75 % throttle: it fails 6 of seed 1's first population
    of 50 random scenarios, so the GA has parents to breed from in every iteration."""
    return 0.75 * heuristic_policy(observations)


@pytest.fixture(scope="module")
def curricula() -> dict[str, tuple[object, dict[float, int]]]:
    """Each GA method's curriculum, and which initial genome each initial gene belongs to."""
    out = {}
    with RolloutPool("lunar-lander", POPULATION) as pool:
        for method in ("gc", "gc-no-mutation", "gc-no-crossover", "random-failure", "single-run"):
            config = build_config(
                "lunar-lander",
                "smoke",
                method=method,
                seed=1,
                overrides={
                    "ga.population_size": POPULATION,
                    "ga.curriculum_size": 1000,
                    "ga.max_iterations": ITERATIONS,
                    "ga.consumption": "generation",
                },
            )
            request = CurriculumRequest(config, 1, weak_lander, pool)
            result = get_method(method).curriculum(request)
            sampler, rng = ScenarioSampler("lunar-lander"), stream(1, "ga", 1)
            initial = [sampler.random(rng) for _ in range(POPULATION)]
            owner = {gene: i for i, g in enumerate(initial) for gene in g.genes}
            out[method] = (result, owner)
    return out


def _sources(genes: tuple[float, ...], owner: dict[float, int]) -> set[int]:
    """Which initial genomes a genome's genes come from."""
    return {owner[g] for g in genes if g in owner}


def test_gc_crosses_parents_and_mutates(curricula) -> None:
    result, owner = curricula["gc"]
    assert result.stats.iterations == ITERATIONS
    genes = {g for genome in result.genomes for g in genome.genes}
    assert genes - owner.keys()  # mutation brought genes of fresh random genomes
    assert any(len(_sources(g.genes, owner)) >= 2 for g in result.genomes)  # crossover


def test_no_mutation_only_recombines_the_initial_genes(curricula) -> None:
    result, owner = curricula["gc-no-mutation"]
    assert all(set(g.genes) <= owner.keys() for g in result.realised)
    assert any(len(_sources(g.genes, owner)) >= 2 for g in result.genomes)


def test_no_crossover_children_descend_from_one_initial_genome(curricula) -> None:
    result, owner = curricula["gc-no-crossover"]
    assert all(len(_sources(g.genes, owner)) <= 1 for g in result.realised)
    bred = [g for g in result.genomes if set(g.genes) - owner.keys()]
    assert bred  # mutants: genes of fresh random genomes


def test_random_failure_curricula_share_no_gene(curricula) -> None:
    result, _ = curricula["random-failure"]
    genes = [gene for genome in result.realised for gene in genome.genes]
    assert len(genes) == len(set(genes)) == 17 * len(result.genomes)
    assert result.stats.episodes == ITERATIONS * POPULATION


def test_single_run_keeps_one_failure(curricula) -> None:
    result, _ = curricula["single-run"]
    assert len(result.genomes) == 1 and result.stats.iterations == 1
    assert result.genomes[0] == curricula["gc"][0].genomes[0]  # the same first failure


def _first_population_failures(result) -> int:
    """How many of the curriculum came from iteration 1 (the random population)."""
    first = result.stats.population_failure_rates[0] * POPULATION
    return round(min(first, len(result.genomes)))


@pytest.mark.parametrize("method", ["gc", "gc-no-mutation", "gc-no-crossover"])
def test_the_bred_share_is_the_curriculum_found_in_bred_populations(curricula, method) -> None:
    result, _ = curricula[method]
    # the curriculum keeps every failure (M_train 1000): those of iterations 2 on were bred
    bred = len(result.genomes) - _first_population_failures(result)
    assert bred > 0 and result.stats.bred_share == bred / len(result.genomes)


def test_random_populations_are_never_bred(curricula) -> None:
    assert curricula["random-failure"][0].stats.bred_share == 0.0
    assert curricula["single-run"][0].stats.bred_share == 0.0  # the first failure, iteration 1


def test_lineages_count_the_founding_failures(curricula) -> None:
    """A bred scenario keeps a failing parent's seed: the GA methods' curricula descend from
    the first population's 6 failures; random failures are each a lineage of their own."""
    for method in ("gc", "gc-no-mutation", "gc-no-crossover"):
        result, _ = curricula[method]
        assert _first_population_failures(result) == 6 < len(result.genomes), method
        assert result.stats.curriculum_lineages == 6, method
    result, _ = curricula["random-failure"]
    assert result.stats.curriculum_lineages == len(result.genomes) == 15
    assert curricula["single-run"][0].stats.curriculum_lineages == 1
