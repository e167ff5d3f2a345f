"""Training methods: what each epoch's curriculum is and how training draws from it.

GC and its ablations (paper, "Ablation Study") differ only in how the curriculum is made:

- ``gc``: Genetic Curriculum. The GA searches for failures of the frozen policy; training
  plays them one per episode, as ``ga.consumption`` says (by default in the order the search
  found them, cycling if the epoch outlasts the curriculum).
- ``gc-no-mutation``: the GA without mutation (it can only recombine its initial genes).
- ``gc-no-crossover``: the GA without crossover (offspring are single-parent mutants).
- ``random-failure``: fresh random populations every iteration, keeping the failures: a
  curriculum of failures that share no genes.
- ``single-run``: a curriculum of ONE failure scenario (the first found), played every
  episode: mean genetic distance 0.
- ``base``: the base RL algorithm on random scenarios of the benchmark (no curriculum).

The environment-controlling baselines choose the training scenarios over a fixed-length
encoding (`gc_lib.encoders`): ``spdl`` (a context distribution moved from easy scenarios
towards the stock distribution, `gc_lib.spdl`) and ``fpo`` (Bayesian optimisation of a
per-group difficulty, `gc_lib.fpo`), and ``poet`` (evolving (environment, agent) pairs,
reporting the best agent, `gc_lib.poet`).

The adversarial baselines train on random scenarios too, against a learned adversary
(`gc_lib.adversarial`): ``rarl`` (external forces), ``rararl`` (risk-averse protagonist and
risk-seeking adversary taking turns), ``pr-mdp`` (the adversary's action replaces the
protagonist's with probability α), ``nr-mdp`` (the executed action mixes in α of the
adversary's).

Every method that searches falls back to random scenarios for an epoch in which it finds no
failure within ``ga.max_iterations`` (``curriculum_size`` 0 in the metrics).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import get_args

from gc_lib.adversarial import ADVERSARIES, AdversarySpec
from gc_lib.curriculum_generation import (
    CurriculumRequest,
    CurriculumResult,
    generate_curriculum,
    search_stats,
    with_realised,
)
from gc_lib.fpo import fpo_curriculum
from gc_lib.learnability import success_probabilities
from gc_lib.poet import poet_curriculum, poet_trainer
from gc_lib.scenarios import ScenarioSampler
from gc_lib.schedules import CurriculumSchedule, MixedSchedule, RandomSchedule, ScenarioSchedule
from gc_lib.seeding import stream
from gc_lib.spdl import spdl_curriculum
from gc_lib.training import TrainingRequest, train_epoch
from schemas import Genome
from schemas.config import MethodId, RunConfig
from schemas.results import TrainStats


@dataclass(frozen=True)
class GASearch:
    """How a GA-based method calls `generate_curriculum`."""

    use_crossover: bool = True
    use_mutation: bool = True
    breed: bool = True
    single_scenario: bool = False


Builder = Callable[[CurriculumRequest], CurriculumResult]
Trainer = Callable[[TrainingRequest], TrainStats]


@dataclass(frozen=True)
class Method:
    id: str
    summary: str
    search: GASearch | None = None
    adversary: AdversarySpec | None = None
    builder: Builder | None = None
    """Makes the curriculum of methods that are neither GA-based nor curriculum-free."""
    trainer: Trainer | None = None
    """Trains an epoch when one agent on one schedule does not describe it (POET)."""


METHODS: dict[str, Method] = {
    m.id: m
    for m in (
        Method("gc", "Genetic Curriculum", GASearch()),
        Method("base", "base RL on random scenarios"),
        Method("gc-no-mutation", "GC without mutation", GASearch(use_mutation=False)),
        Method("gc-no-crossover", "GC without crossover", GASearch(use_crossover=False)),
        Method("random-failure", "random failing scenarios", GASearch(breed=False)),
        Method("single-run", "one failure scenario", GASearch(single_scenario=True)),
        Method("rarl", "RARL: adversarial forces", adversary=ADVERSARIES["rarl"]),
        Method(
            "rararl",
            "RARARL: risk-averse vs risk-seeking, taking turns",
            adversary=ADVERSARIES["rararl"],
        ),
        Method("pr-mdp", "PR-MDP: the adversary takes over", adversary=ADVERSARIES["pr-mdp"]),
        Method("nr-mdp", "NR-MDP: the adversary mixes in", adversary=ADVERSARIES["nr-mdp"]),
        Method("spdl", "SPDL: self-paced context distribution", builder=spdl_curriculum),
        Method("fpo", "FPO: Bayesian optimisation of the training setup", builder=fpo_curriculum),
        Method(
            "poet",
            "POET: evolving (env, agent) pairs",
            builder=poet_curriculum,
            trainer=poet_trainer,
        ),
    )
}
assert set(METHODS) == set(get_args(MethodId)), "schemas.MethodId and METHODS disagree"


def make_curriculum(request: CurriculumRequest) -> CurriculumResult:
    """The curriculum of ``request.epoch`` for the run's method (empty for methods without),
    with the realised scenario of each of its genomes."""
    method = METHODS[request.config.method]
    if method.builder is not None:
        return with_realised(method.builder(request), request.config.benchmark)
    if method.search is None:
        return CurriculumResult(genomes=[], stats=search_stats())
    search = method.search
    config = request.config
    ga = config.ga
    if search.single_scenario:
        ga = ga.model_copy(update={"curriculum_size": 1})
    learnability = None
    if ga.selection == "learnability":
        if request.stochastic_policy is None:
            raise ValueError("ga.selection='learnability' needs the stochastic policy")
        policy = request.stochastic_policy

        def learnability(genomes: list[Genome]) -> list[float]:
            return success_probabilities(
                request.pool,
                policy,
                genomes,
                ga.learnability_rollouts,
                stream(config.seed, "learnability", request.epoch),
            )

    return generate_curriculum(
        request.pool,
        request.policy,
        ga,
        stream(config.seed, "ga", request.epoch),
        use_crossover=search.use_crossover,
        use_mutation=search.use_mutation,
        breed=search.breed,
        on_iteration=request.on_iteration,
        episode_steps=config.steps_per_epoch if ga.consumption == "sized" else None,
        initial=request.previous_curriculum if ga.seed_population else (),
        learnability=learnability,
    )


def train_for_method(request: TrainingRequest) -> TrainStats:
    """Train one epoch of the run's method from ``request.previous`` into ``request.output``."""
    trainer = METHODS[request.config.method].trainer
    if trainer is not None:
        return trainer(request)
    config, epoch = request.config, request.epoch
    schedule = training_schedule(config, epoch, request.curriculum)
    return train_epoch(config, epoch, schedule, request.previous, request.output, request.progress)


def training_schedule(config: RunConfig, epoch: int, curriculum: list[Genome]) -> ScenarioSchedule:
    """Which scenario each training episode of ``epoch`` plays (``ga.consumption``,
    ``ga.random_share``); fresh random scenarios when there is no curriculum."""
    fresh = RandomSchedule(ScenarioSampler(config.benchmark), stream(config.seed, "train", epoch))
    if not curriculum:
        return fresh
    order = None
    if config.ga.consumption in ("shuffled", "sized"):
        order = stream(config.seed, "order", epoch).permutation(len(curriculum)).tolist()
    schedule = CurriculumSchedule(curriculum, order)
    if config.ga.random_share > 0:
        return MixedSchedule(
            schedule, fresh, config.ga.random_share, stream(config.seed, "mix", epoch)
        )
    return schedule
