"""The stress test's searches: the step budget stops them, GA and random search share their
first population on a seed, a failure counts once per realised scenario, and the GA finds the
heuristic lander's failures more often than random draws, in fewer lineages."""

from __future__ import annotations

import numpy as np
import pytest

from gc_lib.ga.search import search_failures
from gc_lib.ga.stress import StressRun, distinct, stress_search, stress_test
from gc_lib.rl.rollout import RolloutPool
from gc_lib.rl.scenarios import ScenarioSampler
from schemas.config import GAConfig

GA = GAConfig(population_size=10, curriculum_size=10, max_iterations=2)


def test_the_budget_stops_the_search_after_the_iteration_that_reaches_it(engines_off) -> None:
    pool = RolloutPool("lunar-lander", 5)
    steps: list[int] = []

    def wanted(found: list) -> int:
        steps.append(pool.env_steps)
        return 1  # met at once: only the budget may stop the search

    outcome = search_failures(
        pool,
        engines_off,
        GA,
        np.random.default_rng(0),
        wanted,
        sampler=ScenarioSampler("lunar-lander"),
        env_step_budget=2500,
    )
    assert outcome.env_steps == steps[-1] >= 2500 > steps[-2]
    assert outcome.iterations == len(steps) > GA.max_iterations  # the iteration cap is off


def test_a_failure_counts_once_per_realised_scenario(engines_off) -> None:
    pool = RolloutPool("lunar-lander", 4)
    genome = ScenarioSampler("lunar-lander").random(np.random.default_rng(3))
    results = pool.run([genome, genome, genome], engines_off)
    assert all(r.failed for r in results)
    assert distinct(results) == [results[0]]


def test_both_searchers_open_with_the_same_population(lander_heuristic) -> None:
    pool = RolloutPool("lunar-lander", 10)
    ga, rnd = (
        stress_search(pool, lander_heuristic, GA, searcher=s, seed=4, env_step_budget=1)
        for s in ("ga", "random")
    )
    assert (ga.iterations, rnd.iterations) == (1, 1)
    assert ga.env_steps == rnd.env_steps and ga.failures == rnd.failures
    with pytest.raises(ValueError, match="searcher: 'bred' is not one of ga, random"):
        stress_search(pool, lander_heuristic, GA, searcher="bred", seed=0, env_step_budget=1)


def test_breeding_from_failures_finds_more_of_them_than_random_draws(lander_heuristic) -> None:
    """Populations of 40 (of 10 the GA has too few failures an iteration to breed from: at
    20 000 steps it found as many as random draws, 4)."""
    ga_config = GA.model_copy(update={"population_size": 40})
    with RolloutPool("lunar-lander", 40) as pool:
        ga, rnd = stress_test(pool, lander_heuristic, ga_config, seeds=[0], env_step_budget=30_000)
    assert [(r.searcher, r.seed) for r in (ga, rnd)] == [("ga", 0), ("random", 0)]
    assert min(ga.env_steps, rnd.env_steps) >= 30_000
    assert (len(ga.failures), len(rnd.failures)) == (16, 5)
    assert ga.per_1000_steps > 2 * rnd.per_1000_steps
    # ... in lineages: the GA's 16 descend from 2 founding failures, bred from one another
    # (closer than random failures, each a lineage of its own, whose 17 draws all differ)
    assert (ga.lineages, rnd.lineages) == (2, 5)
    assert (round(ga.mean_distance, 1), rnd.mean_distance) == (10.6, 17.0)


def test_lineages_are_the_failures_distinct_seeds_and_one_failure_has_no_distance(
    engines_off,
) -> None:
    sampler = ScenarioSampler("lunar-lander")
    founder = sampler.random(np.random.default_rng(3))
    child = founder.with_genes([0.5, *founder.genes[1:]])
    other = sampler.random(np.random.default_rng(4))
    results = RolloutPool("lunar-lander", 3).run([founder, child, other], engines_off)
    assert all(r.failed for r in results)
    run = StressRun("ga", 0, env_steps=1, episodes=3, iterations=1, failures=results)
    assert run.lineages == 2
    # the child differs from its founder in one draw, both from the other in all 17
    assert run.mean_distance == (1 + 17 + 17) / 3
    one = StressRun("ga", 0, env_steps=1, episodes=1, iterations=1, failures=results[:1])
    assert (one.lineages, one.mean_distance) == (1, None)
