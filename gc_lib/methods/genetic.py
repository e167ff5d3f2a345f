"""Genetic Curriculum and its ablations (paper, "Ablation Study"): one method class, the GA's
switches per instance.

- ``gc``: the GA searches for failures of the frozen policy; training plays them one per
  episode, as ``ga.consumption`` says.
- ``gc-no-mutation`` / ``gc-no-crossover``: the GA without one of its operators.
- ``random-failure``: fresh random populations every iteration, keeping the failures.
- ``single-run``: a curriculum of ONE failure scenario, played every episode.

An epoch in which the search finds no failure trains on fresh random scenarios.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from gc_lib.genome.seeding import stream
from gc_lib.methods.method import Method

if TYPE_CHECKING:
    from gc_lib.ga.selection import LearnabilityScorer
    from gc_lib.rl.interface import CurriculumRequest, CurriculumResult
    from schemas import Genome


class GeneticCurriculum(Method):
    """A curriculum of the frozen policy's failures, found by the GA.

    Args:
        id: the method's id.
        summary: what it is, in a few words.
        use_crossover: False: the GA without crossover (``gc-no-crossover``).
        use_mutation: False: the GA without mutation (``gc-no-mutation``).
        breed: False: fresh random populations every iteration (``random-failure``).
        single_scenario: a curriculum of one scenario (``single-run``).
    """

    trains_only = False

    def __init__(
        self,
        id: str,
        summary: str,
        *,
        use_crossover: bool = True,
        use_mutation: bool = True,
        breed: bool = True,
        single_scenario: bool = False,
    ) -> None:
        super().__init__(id, summary)
        self.use_crossover = use_crossover
        self.use_mutation = use_mutation
        self.breed = breed
        self.single_scenario = single_scenario

    def curriculum(self, request: CurriculumRequest) -> CurriculumResult:
        """The GA's failures of the frozen policy (`gc_lib.ga.curriculum.generate_curriculum`).

        Args:
            request: the epoch's request (see `Method.curriculum`).
        """
        from gc_lib.ga.curriculum import (
            generate_curriculum,  # here: imports torch (see gc_lib.methods.method)
        )

        config = request.config
        ga = config.ga
        if self.single_scenario:
            ga = ga.model_copy(update={"curriculum_size": 1})
        return generate_curriculum(
            request.pool,
            request.policy,
            ga,
            stream(config.seed, "ga", request.epoch),
            use_crossover=self.use_crossover,
            use_mutation=self.use_mutation,
            breed=self.breed,
            on_iteration=request.on_iteration,
            episode_steps=config.steps_per_epoch if ga.consumption == "sized" else None,
            initial=request.previous_curriculum if ga.seed_population else (),
            learnability=_learnability(request) if ga.selection == "learnability" else None,
        )


def _learnability(request: CurriculumRequest) -> LearnabilityScorer:
    """Success probabilities of the exploring policy (``ga.selection="learnability"``)."""
    from gc_lib.ga.learnability import (
        success_probabilities,  # here: imports torch (see gc_lib.methods.method)
    )

    if request.stochastic_policy is None:
        raise ValueError("ga.selection='learnability' needs the stochastic policy")
    policy, config = request.stochastic_policy, request.config

    def score(genomes: list[Genome]) -> list[float]:
        return success_probabilities(
            request.pool,
            policy,
            genomes,
            config.ga.learnability_rollouts,
            stream(config.seed, "learnability", request.epoch),
        )

    return score
