"""A stress test of a frozen policy: its failing scenarios searched for within an
environment-step budget, by the GA and by random draws, seed by seed.

The GA runs its search (`gc_lib.ga.search.search_failures`) with the run's GA settings, but
stops on the step budget instead of a curriculum's size: each iteration plays a population
with the policy, and the next is bred from its failures. Random search plays fresh random
populations of the same size under the same budget (the RandomFailure ablation's search). For
one seed both draw the same first population, so the two are paired. A failure counts once
per distinct realised scenario (breeding can find one scenario twice). What a searcher is
worth here is its failures found per 1000 environment steps, and how many separate ones: a bred
scenario keeps the seed of a failing parent (`gc_lib.ga.operators.crossover`), so the GA's
failures come in lineages, one per founding failure (a random draw that failed), whose members
share ancestry and many genes; `StressRun.lineages` counts them, `StressRun.mean_distance`
says how far apart the failures are. Every random draw founds its own lineage.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from gc_lib.ga.search import search_failures
from gc_lib.ga.stats import lineage_count
from gc_lib.genome.distance import distance_matrix
from gc_lib.rl.policies import Policy
from gc_lib.rl.rollout import EpisodeResult, RolloutPool
from gc_lib.rl.scenarios import ScenarioSampler
from schemas import Genome
from schemas.config import GAConfig

SEARCHERS = ("ga", "random")


@dataclass(frozen=True)
class StressRun:
    """One searcher's search on one seed."""

    searcher: str
    seed: int
    env_steps: int
    episodes: int
    iterations: int
    failures: list[EpisodeResult]
    """The distinct failures, in the order found."""

    @property
    def per_1000_steps(self) -> float:
        return 1000 * len(self.failures) / self.env_steps if self.env_steps else 0.0

    @property
    def lineages(self) -> int:
        """The failures' distinct seeds: one lineage per founding failure (bred scenarios keep
        a failing parent's seed; random draws have seeds of their own)."""
        return lineage_count([r.genome for r in self.failures])

    @property
    def mean_distance(self) -> float | None:
        """The mean genetic distance between two of the failures (edit distance of realised
        scenarios, `gc_lib.genome.distance`); None for fewer than two."""
        count = len(self.failures)
        if count < 2:
            return None
        matrix = distance_matrix([r.realised for r in self.failures])
        return float(matrix[np.triu_indices(count, 1)].mean())


def distinct(failures: list[EpisodeResult]) -> list[EpisodeResult]:
    """The failures, each realised scenario once (its first finding), in the order found.

    Args:
        failures: the failures, in the order found.
    """
    seen: set[str] = set()
    kept = []
    for result in failures:
        key = _key(result.realised)
        if key not in seen:
            seen.add(key)
            kept.append(result)
    return kept


def _key(genome: Genome) -> str:
    return genome.model_dump_json()


def stress_search(
    pool: RolloutPool,
    policy: Policy,
    ga: GAConfig,
    *,
    searcher: str,
    seed: int,
    env_step_budget: int,
    sampler: ScenarioSampler | None = None,
) -> StressRun:
    """One searcher (``"ga"`` or ``"random"``) on ``policy`` for ``env_step_budget`` steps.

    Args:
        pool: the environments the policy plays in (its benchmark and options).
        policy: the frozen policy under test.
        ga: population size, breeding and mutation settings (the stopping rules are replaced
            by the budget).
        searcher: ``"ga"`` breeds each population from the last one's failures; ``"random"``
            draws each afresh.
        seed: the search's random stream (the same first population for both searchers).
        env_step_budget: whole iterations run until the search has taken this many steps.
        sampler: draws random scenarios (default: the pool's benchmark's).
    """
    if searcher not in SEARCHERS:
        raise ValueError(f"searcher: {searcher!r} is not one of {', '.join(SEARCHERS)}")
    if env_step_budget < 1:
        raise ValueError(f"env_step_budget: must be at least 1, got {env_step_budget}")
    outcome = search_failures(
        pool,
        policy,
        ga,
        np.random.default_rng(seed),
        lambda _: np.iinfo(np.int64).max,
        sampler=sampler or ScenarioSampler(pool.benchmark),
        breed=searcher == "ga",
        env_step_budget=env_step_budget,
    )
    return StressRun(
        searcher=searcher,
        seed=seed,
        env_steps=outcome.env_steps,
        episodes=outcome.episodes,
        iterations=outcome.iterations,
        failures=distinct(outcome.failures),
    )


def stress_test(
    pool: RolloutPool,
    policy: Policy,
    ga: GAConfig,
    *,
    seeds: list[int],
    env_step_budget: int,
    on_run: Callable[[StressRun], None] | None = None,
) -> list[StressRun]:
    """Both searchers on every seed (GA first, then random), each called back when done.

    Args:
        pool: the environments the policy plays in (its benchmark and options).
        policy: the frozen policy under test.
        ga: population size, breeding and mutation settings (see `stress_search`).
        seeds: the seeds, one pair of runs each.
        env_step_budget: each run's step budget (see `stress_search`).
        on_run: called with each run once done (None: not called).
    """
    runs = []
    for seed in seeds:
        for searcher in SEARCHERS:
            run = stress_search(
                pool, policy, ga, searcher=searcher, seed=seed, env_step_budget=env_step_budget
            )
            runs.append(run)
            if on_run is not None:
                on_run(run)
    return runs
