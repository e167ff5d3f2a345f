"""The GA's search for failures: the inner loop of the paper's Algorithm 1.

Each iteration evaluates the population with the frozen policy and keeps its failures, in
evaluation order. It stops once enough failures are found (and at least ``min_iterations``
ran) or after ``max_iterations``; otherwise the next population is bred from this iteration's
failures (`gc_lib.ga.operators.next_population`). Which failures become the curriculum is
`gc_lib.ga.selection`'s business.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from gc_lib.ga.operators import next_population
from gc_lib.rl.interface import IterationReport
from gc_lib.rl.policies import Policy
from gc_lib.rl.rollout import EpisodeResult, RolloutPool
from gc_lib.rl.scenarios import ScenarioSampler
from schemas import Genome
from schemas.config import GAConfig


@dataclass
class SearchOutcome:
    """Every failure the search found, and where."""

    failures: list[EpisodeResult] = field(default_factory=list)
    """In generation order."""
    per_iteration: list[list[EpisodeResult]] = field(default_factory=list)
    bred: set[int] = field(default_factory=set)
    """``id()`` of the failures found in a population the GA bred (not a random one)."""
    failure_rates: list[float] = field(default_factory=list)
    episodes: int = 0
    env_steps: int = 0

    @property
    def iterations(self) -> int:
        return len(self.per_iteration)

    def bred_share(self, kept: Sequence[EpisodeResult]) -> float:
        """Share of ``kept`` found in bred populations (0 for an empty curriculum).

        Args:
            kept: the failures kept for the curriculum (these very objects: they are matched by
                ``id()``).
        """
        return sum(id(r) in self.bred for r in kept) / len(kept) if kept else 0.0


def _bred(
    parents: list[Genome],
    config: GAConfig,
    rng: np.random.Generator,
    random_genome: Callable[[], Genome],
    use_crossover: bool,
    use_mutation: bool,
) -> list[Genome]:
    return next_population(
        parents,
        config.population_size,
        rng,
        random_genome,
        mutation_prob=config.mutation_prob,
        use_crossover=use_crossover,
        use_mutation=use_mutation,
        rule=config.parent_selection,
    )


def search_failures(
    pool: RolloutPool,
    policy: Policy,
    config: GAConfig,
    rng: np.random.Generator,
    wanted: Callable[[list[EpisodeResult]], int],
    *,
    sampler: ScenarioSampler,
    use_crossover: bool = True,
    use_mutation: bool = True,
    breed: bool = True,
    on_iteration: Callable[[IterationReport], None] | None = None,
    initial: Sequence[Genome] = (),
    env_step_budget: int | None = None,
) -> SearchOutcome:
    """Search until ``wanted(failures so far)`` failures are found (see the module docstring).

    ``breed=False`` draws every population afresh (the RandomFailure ablation); the crossover
    and mutation switches give the NoCrossover / NoMutation ablations. ``initial`` genomes open
    the first population (``ga.seed_population``), random ones fill it up. With
    ``env_step_budget`` the search instead runs whole iterations until it has taken that many
    environment steps (`gc_lib.ga.stress`), however many failures it finds.

    Args:
        pool: the environments the policy plays in.
        policy: the frozen policy under test.
        config: population size, iteration bounds, breeding and mutation settings.
        rng: the search's random stream (random genomes and breeding).
        wanted: how many failures to find, given those found so far.
        sampler: draws random scenarios.
        use_crossover: False: the NoCrossover ablation.
        use_mutation: False: the NoMutation ablation.
        breed: False: every population drawn afresh (the RandomFailure ablation).
        on_iteration: called with each iteration's report (None: not reported).
        initial: genomes that open the first population (at most ``population_size``).
        env_step_budget: stop on this many environment steps instead (None: stop on ``wanted``).
    """

    def random_genome() -> Genome:
        return sampler.random(rng)

    steps_before = pool.env_steps
    population = list(initial[: config.population_size])
    population += [random_genome() for _ in range(config.population_size - len(population))]
    outcome = SearchOutcome()
    population_bred = False
    last = config.max_iterations if env_step_budget is None else sys.maxsize
    for iteration in range(1, last + 1):
        results = pool.run(population, policy)
        outcome.episodes += len(results)
        failures = [r for r in results if r.failed]
        outcome.failure_rates.append(len(failures) / len(results))
        outcome.failures.extend(failures)
        outcome.per_iteration.append(failures)
        if population_bred:
            outcome.bred.update(id(r) for r in failures)
        search = wanted(outcome.failures)
        if on_iteration is not None:
            on_iteration(
                IterationReport(
                    iteration=iteration,
                    max_iterations=last,
                    population=len(results),
                    failures=len(failures),
                    curriculum=min(len(outcome.failures), search),
                    curriculum_target=search,
                )
            )
        enough = len(outcome.failures) >= search and iteration >= config.min_iterations
        if env_step_budget is not None:
            enough = pool.env_steps - steps_before >= env_step_budget
        if enough or iteration == last:
            break
        if breed:
            parents = [r.realised if config.breed_on == "realised" else r.genome for r in failures]
            population = _bred(parents, config, rng, random_genome, use_crossover, use_mutation)
            population_bred = bool(parents)  # no failures: next_population draws at random
        else:
            population = [random_genome() for _ in range(config.population_size)]
            population_bred = False
    outcome.env_steps = pool.env_steps - steps_before
    return outcome
