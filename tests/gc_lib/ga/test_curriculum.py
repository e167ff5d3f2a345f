"""The GA loop: collection order, stopping and sizing rules, realised scenarios, statistics,
learnability selection, and that breeding finds failures."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from gc_lib.ga.curriculum import generate_curriculum
from gc_lib.ga.learnability import success_probabilities
from gc_lib.ga.selection import sized_target
from gc_lib.rl.rollout import RolloutPool
from gc_lib.rl.scenarios import ScenarioSampler
from schemas.config import GAConfig


def test_all_failing_policy_fills_the_curriculum_in_one_iteration(engines_off) -> None:
    config = GAConfig(population_size=12, curriculum_size=10, max_iterations=5)
    reports = []
    result = generate_curriculum(
        RolloutPool("lunar-lander", 6),
        engines_off,
        config,
        np.random.default_rng(7),
        on_iteration=reports.append,
    )
    sampler, rng = ScenarioSampler("lunar-lander"), np.random.default_rng(7)
    initial_population = [sampler.random(rng) for _ in range(12)]
    assert result.genomes == initial_population[:10]  # generation order, truncated to M_train
    stats_ = result.stats
    assert (stats_.iterations, stats_.episodes, stats_.failures_found) == (1, 12, 12)
    assert stats_.curriculum_size == 10 and stats_.population_failure_rates == [1.0]
    assert stats_.mean_genome_length == 17.0
    assert stats_.curriculum_genetic_distance == 17.0  # independent random genomes share no gene
    assert [(r.iteration, r.failures, r.curriculum) for r in reports] == [(1, 12, 10)]


def test_breeding_from_failures_finds_failures_far_more_often(lander_heuristic) -> None:
    """The heuristic lander fails ~2% of random scenarios; bred populations fail far more."""
    config = GAConfig(population_size=100, curriculum_size=10_000, max_iterations=5)
    pool = RolloutPool("lunar-lander", 50)
    result = generate_curriculum(pool, lander_heuristic, config, np.random.default_rng(1))
    assert result.stats.iterations == 5
    rates = result.stats.population_failure_rates[1:]  # 400 bred scenarios
    assert len(rates) == 4
    sampler, rng = ScenarioSampler("lunar-lander"), np.random.default_rng(123)
    random_results = RolloutPool("lunar-lander", 50).run(
        [sampler.random(rng) for _ in range(400)], lander_heuristic
    )
    random_rate = np.mean([r.failed for r in random_results])
    bred_failures = round(sum(rates) * 100)
    assert np.mean(rates) > 3 * random_rate
    test = stats.binomtest(bred_failures, 400, max(random_rate, 0.01), alternative="greater")
    assert test.pvalue < 1e-6


def test_random_failure_mode_never_breeds(lander_heuristic) -> None:
    config = GAConfig(population_size=50, curriculum_size=10_000, max_iterations=3)
    result = generate_curriculum(
        RolloutPool("lunar-lander", 50),
        lander_heuristic,
        config,
        np.random.default_rng(0),
        breed=False,
    )
    assert all(len(g) == 17 for g in result.genomes)  # fresh random genomes only
    assert result.stats.episodes == 150


def test_no_mutation_curricula_only_recombine_initial_genes(lander_heuristic) -> None:
    config = GAConfig(population_size=60, curriculum_size=10_000, max_iterations=4)
    rng_seed = 3
    result = generate_curriculum(
        RolloutPool("lunar-lander", 60),
        lander_heuristic,
        config,
        np.random.default_rng(rng_seed),
        use_mutation=False,
    )
    sampler, rng = ScenarioSampler("lunar-lander"), np.random.default_rng(rng_seed)
    initial_genes = {gene for _ in range(60) for gene in sampler.random(rng).genes}
    assert result.genomes and all(set(g.genes) <= initial_genes for g in result.genomes)


def test_sized_target_is_the_expected_number_of_episodes() -> None:
    assert sized_target(100, 10_000, [1000, 1000]) == 10  # hovering to the 1000-step budget
    assert sized_target(100, 10_000, [300, 301]) == 34  # ceil(10000 / 300.5)
    assert sized_target(100, 10_000, [50]) == 100  # capped at curriculum_size
    assert sized_target(100, 10, [1000]) == 1  # at least one scenario
    assert sized_target(100, 10_000, []) == 100  # nothing measured yet


def test_curriculum_holds_realised_scenarios_and_fallback_figures(engines_off) -> None:
    """Genomes shorter than the 17 draws take the rest from their seed: the curriculum records
    what was drawn, and the stats count the fallback draws."""
    sampler = ScenarioSampler("lunar-lander")
    full = [sampler.genome(seed) for seed in range(4)]
    short = [g.with_genes(g.genes[:14]) for g in full[:2]]  # the failure drawn from the seed
    config = GAConfig(population_size=4, curriculum_size=4, max_iterations=1)
    result = generate_curriculum(
        RolloutPool("lunar-lander", 4),
        engines_off,
        config,
        np.random.default_rng(0),
        initial=[*short, *full[2:]],
    )
    assert result.genomes == [*short, *full[2:]]  # seeded population, all failing
    assert [len(r) for r in result.realised] == [17, 17, 17, 17]
    assert result.realised[2:] == full[2:]
    assert [r.genes[:14] for r in result.realised[:2]] == [g.genes for g in short]
    assert result.stats.fallback_share == 0.5 and result.stats.mean_fallback_draws == 1.5
    assert result.stats.mean_genome_length == 15.5 and result.stats.mean_realised_length == 17
    replayed = [sampler.realise(g) for g in result.genomes]
    assert replayed == result.realised  # a realised scenario is what the genome plays


def test_learnability_keeps_the_failures_of_highest_p_times_one_minus_p(engines_off) -> None:
    """With a scorer saying each failure's success probability, the search collects twice the
    target and keeps those nearest p = 0.5, in generation order."""
    config = GAConfig(
        population_size=8, curriculum_size=3, max_iterations=1, selection="learnability"
    )
    probabilities = [0.0, 0.5, 1.0, 0.25, 0.0, 0.75]  # for the first 6 (= 2 x 3) failures

    def scorer(genomes: list) -> list[float]:
        assert len(genomes) == 6
        return probabilities

    result = generate_curriculum(
        RolloutPool("lunar-lander", 8),
        engines_off,
        config,
        np.random.default_rng(1),
        learnability=scorer,
    )
    sampler, rng = ScenarioSampler("lunar-lander"), np.random.default_rng(1)
    population = [sampler.random(rng) for _ in range(8)]
    assert result.genomes == [population[1], population[3], population[5]]
    assert result.stats.extra["learnability"] == pytest.approx((0.25 + 0.1875 + 0.1875) / 3)
    assert result.stats.extra["solvable_share"] == 1.0


def test_success_probabilities_of_a_stochastic_rollout(lander_heuristic, engines_off) -> None:
    """The heuristic lander lands the stock scenarios of these seeds; engines off never does."""
    sampler = ScenarioSampler("lunar-lander")
    genomes = [sampler.genome(seed) for seed in range(6)]
    pool = RolloutPool("lunar-lander", 12)
    crash = success_probabilities(pool, engines_off, genomes, 2, np.random.default_rng(0))
    assert crash == [0.0] * 6
    landed = [r.failed for r in pool.run(genomes, lander_heuristic)]
    lands = success_probabilities(pool, lander_heuristic, genomes, 3, np.random.default_rng(0))
    assert lands == [0.0 if failed else 1.0 for failed in landed] and sum(lands) >= 5


def test_latest_preference_trains_on_what_breeding_produced() -> None:
    """At least 3 iterations, curriculum filled from the newest failures: none of them is a
    failure of the random first population (with 'first', all of them are)."""
    from tests.gc_lib.methods.test_ga_methods import weak_lander

    base = GAConfig(population_size=60, curriculum_size=6, max_iterations=3, min_iterations=3)
    pool = RolloutPool("lunar-lander", 60)
    first = generate_curriculum(pool, weak_lander, base, np.random.default_rng(5))
    latest = generate_curriculum(
        pool, weak_lander, base.model_copy(update={"prefer": "latest"}), np.random.default_rng(5)
    )
    assert first.stats.iterations == latest.stats.iterations == 3  # min_iterations holds
    sampler, rng = ScenarioSampler("lunar-lander"), np.random.default_rng(5)
    initial = {sampler.random(rng) for _ in range(60)}
    assert all(g in initial for g in first.genomes)
    assert not any(g in initial for g in latest.genomes) and len(latest.genomes) == 6
    stopped = generate_curriculum(
        pool, weak_lander, base.model_copy(update={"min_iterations": 1}), np.random.default_rng(5)
    )
    assert stopped.stats.iterations == 1 and stopped.genomes == first.genomes
