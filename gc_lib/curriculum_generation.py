"""Curriculum generation by the genetic algorithm: the inner loop of the paper's Algorithm 1.

Each iteration evaluates the population with the frozen policy, appends the failing genomes to
the curriculum in evaluation order, and stops once the curriculum holds ``curriculum_size``
failures (or after ``max_iterations``). Otherwise the next population is bred from this
iteration's failures (`gc_lib.genetic_operators.next_population`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from gc_lib.genetic_distance import mean_consecutive_distance
from gc_lib.genetic_operators import next_population
from gc_lib.policies import Policy
from gc_lib.rollout import EpisodeResult, RolloutPool
from gc_lib.scenarios import ScenarioSampler
from schemas import Genome
from schemas.config import GAConfig, RunConfig
from schemas.results import SearchStats


@dataclass(frozen=True)
class IterationReport:
    """Progress of one GA iteration (for logs and progress displays)."""

    iteration: int
    max_iterations: int
    population: int
    failures: int
    curriculum: int
    curriculum_target: int


@dataclass
class CurriculumResult:
    """The curriculum (failures in generation order) and how the search got there."""

    genomes: list[Genome]
    stats: SearchStats
    state: dict[str, Any] | None = None
    """Method state to carry into the next epoch (SPDL's distribution, FPO's GP data)."""
    realised: list[Genome] = field(default_factory=list)
    """The scenario each genome realised (parallel to ``genomes``; empty: not yet realised)."""


@dataclass
class CurriculumRequest:
    """Everything a method needs to make one epoch's curriculum (GA or not)."""

    config: RunConfig
    epoch: int
    policy: Policy
    pool: RolloutPool
    state: dict[str, Any] | None = None
    """The method's state after the previous epoch (SPDL's distribution, FPO's GP data)."""
    on_iteration: Callable[[IterationReport], None] | None = None
    previous: Path | None = None
    """Checkpoint directory of the previous epoch (POET scores all its pairs' agents)."""
    previous_curriculum: list[Genome] = field(default_factory=list)
    """The previous epoch's curriculum, realised (``ga.seed_population`` starts from it)."""
    stochastic_policy: Policy | None = None
    """The policy with its exploration noise (``ga.selection="learnability"`` rolls it out)."""


def curriculum_stats(
    genomes: Sequence[Genome], realised: Sequence[Genome], genes_used: Sequence[int] | None = None
) -> dict[str, float]:
    """Length, fallback and distance figures of a curriculum (for `SearchStats`).

    ``genes_used`` (per scenario, how many of its own genes it consumed) gives the fallback
    figures; without it they are computed as if every draw came from the genes.
    """
    if not genomes:
        return {}
    used = list(genes_used) if genes_used is not None else [len(r) for r in realised]
    fallback = [len(r) - u for r, u in zip(realised, used, strict=True)]
    return {
        "mean_genome_length": float(np.mean([len(g) for g in genomes])),
        "mean_realised_length": float(np.mean([len(r) for r in realised])),
        "fallback_share": float(np.mean([f > 0 for f in fallback])),
        "mean_fallback_draws": float(np.mean(fallback)),
        "curriculum_genetic_distance": mean_consecutive_distance(realised),
    }


def search_stats(
    curriculum: Sequence[Genome] = (),
    realised: Sequence[Genome] = (),
    genes_used: Sequence[int] | None = None,
    *,
    iterations: int = 0,
    episodes: int = 0,
    env_steps: int = 0,
    failures_found: int = 0,
    population_failure_rates: Sequence[float] = (),
    seconds: float = 0.0,
    extra: dict[str, float] | None = None,
    bred_share: float = 0.0,
) -> SearchStats:
    """The one way every method builds its `SearchStats`; no argument: an epoch without a
    search (``base``, the adversarial methods). The curriculum figures are computed on the
    realised scenarios; a search that does not roll its curriculum out leaves ``realised``
    empty and `with_realised` fills them in."""
    figures = {
        "mean_genome_length": float(np.mean([len(g) for g in curriculum])) if curriculum else 0.0,
        "curriculum_genetic_distance": 0.0,
    }
    if realised:
        figures.update(curriculum_stats(curriculum, realised, genes_used))
    return SearchStats(
        iterations=iterations,
        episodes=episodes,
        env_steps=env_steps,
        failures_found=failures_found,
        curriculum_size=len(curriculum),
        population_failure_rates=list(population_failure_rates),
        seconds=seconds,
        extra=extra or {},
        bred_share=bred_share,
        **figures,
    )


def one_shot_stats(
    curriculum: list[Genome],
    results: list[EpisodeResult],
    env_steps: int,
    seconds: float,
    extra: dict[str, float],
) -> SearchStats:
    """Stats of a one-shot search (SPDL, FPO): ``results`` are its rollouts."""
    failures = sum(r.failed for r in results)
    return search_stats(
        curriculum,
        iterations=1 if results else 0,
        episodes=len(results),
        env_steps=env_steps,
        failures_found=failures,
        population_failure_rates=[failures / len(results)] if results else [],
        seconds=seconds,
        extra=extra,
    )


def with_realised(result: CurriculumResult, benchmark: str) -> CurriculumResult:
    """``result`` with its realised scenarios and the stats computed on them.

    The GA records them from its rollouts; the other searches' curricula are realised here
    (each benchmark draws its whole scenario at reset).
    """
    if result.realised or not result.genomes:
        return result
    sampler = ScenarioSampler(benchmark)
    try:
        used, realised = [], []
        for genome in result.genomes:
            realised.append(sampler.realise(genome))
            used.append(sampler.genes_used)
    finally:
        sampler.close()
    stats = result.stats.model_copy(update=curriculum_stats(result.genomes, realised, used))
    return replace(result, realised=realised, stats=stats)


def sized_target(curriculum_size: int, episode_steps: int, lengths: Sequence[int]) -> int:
    """How many scenarios an epoch of ``episode_steps`` steps plays about once each.

    ``episode_steps / mean(lengths)`` (rounded up), where ``lengths`` are the frozen policy's
    episode lengths on the failures found so far; never more than ``curriculum_size``.
    """
    if not lengths:
        return curriculum_size
    return max(1, min(curriculum_size, math.ceil(episode_steps / float(np.mean(lengths)))))


LearnabilityScorer = Callable[[list[Genome]], list[float]]
"""Success probability of the current policy on each scenario (``ga.selection="learnability"``)."""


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

    ``breed=False`` draws every population afresh (the RandomFailure ablation); the crossover
    and mutation switches give the NoCrossover / NoMutation ablations. ``episode_steps`` (the
    epoch's training steps, for ``ga.consumption="sized"``) caps the curriculum at the number
    of episodes the epoch is expected to play (`sized_target`). ``initial`` genomes open the
    first population (``ga.seed_population``), random ones fill it up. The search runs at least
    ``ga.min_iterations`` iterations; ``ga.prefer="latest"`` fills the curriculum from the
    newest iterations' failures instead of the first found. With ``learnability``
    (``ga.selection="learnability"``) the search collects ``learnability_pool`` times the
    target, and keeps the failures of highest ``p (1 - p)``.
    """
    start = time.perf_counter()
    sampler = sampler or ScenarioSampler(pool.benchmark)

    def random_genome() -> Genome:
        return sampler.random(rng)

    def wanted(found: list[EpisodeResult]) -> tuple[int, int]:
        """(curriculum target, failures to search for)."""
        target = config.curriculum_size
        if episode_steps is not None:
            target = sized_target(target, episode_steps, [r.length for r in found])
        if learnability is None:
            return target, target
        return target, math.ceil(config.learnability_pool * target)

    steps_before = pool.env_steps
    population = list(initial[: config.population_size])
    population += [random_genome() for _ in range(config.population_size - len(population))]
    found: list[EpisodeResult] = []
    batches: list[list[EpisodeResult]] = []
    bred: set[int] = set()  # ids of failures found in a population made by breeding
    population_bred = False
    rates: list[float] = []
    episodes = 0
    iteration = 0
    for iteration in range(1, config.max_iterations + 1):
        results = pool.run(population, policy)
        episodes += len(results)
        failures = [r for r in results if r.failed]
        rates.append(len(failures) / len(results))
        found.extend(failures)
        batches.append(failures)
        if population_bred:
            bred.update(id(r) for r in failures)
        target, search = wanted(found)
        if on_iteration is not None:
            on_iteration(
                IterationReport(
                    iteration=iteration,
                    max_iterations=config.max_iterations,
                    population=len(results),
                    failures=len(failures),
                    curriculum=min(len(found), search),
                    curriculum_target=search,
                )
            )
        enough = len(found) >= search and iteration >= config.min_iterations
        if enough or iteration == config.max_iterations:
            break
        if breed:
            parents = [r.realised if config.breed_on == "realised" else r.genome for r in failures]
            population = next_population(
                parents,
                config.population_size,
                rng,
                random_genome,
                mutation_prob=config.mutation_prob,
                use_crossover=use_crossover,
                use_mutation=use_mutation,
                rule=config.parent_selection,
            )
            population_bred = bool(parents)  # no failures: next_population draws at random
        else:
            population = [random_genome() for _ in range(config.population_size)]
    target, search = wanted(found)
    if config.prefer == "latest":  # the newest iterations' failures, kept in generation order
        position = {id(r): i for i, r in enumerate(found)}
        newest = [r for batch in reversed(batches) for r in batch][:search]
        kept = sorted(newest, key=lambda r: position[id(r)])
    else:
        kept = found[:search]
    extra: dict[str, float] = {"curriculum_target": float(target)}
    if learnability is not None and kept:
        success = learnability([r.realised for r in kept])
        scores = [p * (1.0 - p) for p in success]
        best = sorted(range(len(kept)), key=lambda i: -scores[i])[:target]
        chosen = sorted(best)  # generation order among the kept
        extra["learnability"] = float(np.mean([scores[i] for i in chosen]))
        extra["solvable_share"] = float(np.mean([success[i] > 0 for i in chosen]))
        kept = [kept[i] for i in chosen]
    kept = kept[:target]
    genomes = [r.genome for r in kept]
    realised = [r.realised for r in kept]
    stats = search_stats(
        genomes,
        realised,
        [r.genes_used for r in kept],
        iterations=iteration,
        episodes=episodes,
        env_steps=pool.env_steps - steps_before,
        failures_found=len(found),
        population_failure_rates=rates,
        seconds=time.perf_counter() - start,
        extra=extra,
        bred_share=sum(id(r) in bred for r in kept) / len(kept) if kept else 0.0,
    )
    return CurriculumResult(genomes=genomes, stats=stats, realised=realised)
