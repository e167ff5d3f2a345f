"""An epoch's Genetic Curriculum: search (`gc_lib.ga.search`), then selection
(`gc_lib.ga.selection`), then the curriculum's figures (`gc_lib.ga.stats`)."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np

from gc_lib.ga.search import search_failures
from gc_lib.ga.selection import (
    LearnabilityScorer,
    curriculum_target,
    failures_to_search,
    most_learnable,
    preferred,
)
from gc_lib.ga.stats import search_stats
from gc_lib.rl.interface import CurriculumResult, IterationReport
from gc_lib.rl.policies import Policy
from gc_lib.rl.rollout import EpisodeResult, RolloutPool
from gc_lib.rl.scenarios import ScenarioSampler
from schemas import Genome
from schemas.config import GAConfig


def generate_curriculum(
    pool: RolloutPool,
    policy: Policy,
    config: GAConfig,
    rng: np.random.Generator,
    *,
    sampler: ScenarioSampler | None = None,
    use_crossover: bool = True,
    use_mutation: bool = True,
    breed: bool = True,
    on_iteration: Callable[[IterationReport], None] | None = None,
    episode_steps: int | None = None,
    initial: Sequence[Genome] = (),
    learnability: LearnabilityScorer | None = None,
) -> CurriculumResult:
    """Search for scenarios ``policy`` fails; return them as the next epoch's curriculum.

    The switches and ``initial`` go to `search_failures`; ``episode_steps`` (for
    ``ga.consumption="sized"``) and ``learnability`` to `gc_lib.ga.selection`.

    Args:
        pool: the environments the policy plays in.
        policy: the frozen policy the failures are searched for.
        config: the run's GA settings.
        rng: the search's random stream (the epoch's ``ga`` stream).
        sampler: draws random scenarios (default: the pool's benchmark's).
        use_crossover: False: the NoCrossover ablation (see `search_failures`).
        use_mutation: False: the NoMutation ablation.
        breed: False: every population drawn afresh (the RandomFailure ablation).
        on_iteration: called with each iteration's report (None: not reported).
        episode_steps: the steps the epoch will train (``ga.consumption="sized"``; None: the
            curriculum is ``curriculum_size`` scenarios).
        initial: genomes that open the first population (``ga.seed_population``).
        learnability: scores the failures' success probabilities (``ga.selection="learnability"``;
            None: no learnability selection).
    """
    start = time.perf_counter()
    steps_before = pool.env_steps  # the search's and the learnability probe's steps

    def wanted(found: list[EpisodeResult]) -> int:
        target = curriculum_target(config, found, episode_steps)
        return failures_to_search(config, target, learnability is not None)

    outcome = search_failures(
        pool,
        policy,
        config,
        rng,
        wanted,
        sampler=sampler or ScenarioSampler(pool.benchmark),
        use_crossover=use_crossover,
        use_mutation=use_mutation,
        breed=breed,
        on_iteration=on_iteration,
        initial=initial,
    )
    target = curriculum_target(config, outcome.failures, episode_steps)
    kept = preferred(outcome, config, wanted(outcome.failures))
    extra: dict[str, float] = {"curriculum_target": float(target)}
    if learnability is not None:
        kept, learnable = most_learnable(kept, learnability, target)
        extra.update(learnable)
    kept = kept[:target]
    stats = search_stats(
        [r.genome for r in kept],
        [r.realised for r in kept],
        [r.genes_used for r in kept],
        iterations=outcome.iterations,
        episodes=outcome.episodes,
        env_steps=pool.env_steps - steps_before,
        failures_found=len(outcome.failures),
        population_failure_rates=outcome.failure_rates,
        seconds=time.perf_counter() - start,
        extra=extra,
        bred_share=outcome.bred_share(kept),
    )
    return CurriculumResult(
        genomes=[r.genome for r in kept], stats=stats, realised=[r.realised for r in kept]
    )
