"""What a training method is: the shared base every method builds on, as SB3's algorithms
build on ``BaseAlgorithm``.

A `Method` says what it needs (the built-in benchmarks' fixed-length encoders or adversary
hooks; SB3's PyTorch internals), whether it can warm-start from one policy, and implements
the three things an epoch asks of it. The defaults are the base algorithm's: one agent, no
curriculum (fresh random scenarios), trained on `training_schedule`.

The method modules import their machinery (simulators, SB3, JAX) when a method runs, not when
the registry is read: ``gcurriculum --help`` and config checks stay quick.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from gc_lib.genome.seeding import stream
from gc_lib.rl.scenarios import ScenarioSampler
from gc_lib.rl.schedules import CurriculumSchedule, MixedSchedule, RandomSchedule

if TYPE_CHECKING:
    from gc_lib.rl.interface import CurriculumRequest, CurriculumResult, TrainingRequest
    from gc_lib.rl.schedules import ScenarioSchedule
    from schemas import Genome
    from schemas.config import RunConfig
    from schemas.results import TrainStats


class Method:
    """One training method; subclasses override what differs from the base algorithm.

    Args:
        id: the method's id (``--method``, a key of `gc_lib.methods.registry.METHODS`).
        summary: what it is, in a few words (``gcurriculum methods``).
    """

    needs: str | None = None
    """What only the built-in benchmarks provide, if the method needs it (None: it runs on any
    gymnasium environment)."""
    sb3_only: str | None = None
    """Why the method runs on the ``sb3`` backend only (None: on every backend)."""
    warm_start: bool = True
    """Whether the method can start from a single policy (``init_from``, ``retrain``)."""
    trains_only: bool = True
    """Whether an epoch only trains the agent, as base's does. A method that also searches
    scenarios, trains an adversary or evolves several agents takes longer per epoch; a
    comparison on several workers starts its runs first within each seed."""

    def __init__(self, id: str, summary: str) -> None:
        self.id = id
        self.summary = summary

    def initial_checkpoint(self, config: RunConfig, directory: Path) -> None:
        """Write the untrained agent(s) of epoch 0.

        Args:
            config: the run's configuration.
            directory: epoch 0's checkpoint directory.
        """
        from gc_lib.rl.training import (
            initial_checkpoint,  # here: imports torch, and every command reads the method registry
        )

        initial_checkpoint(config, directory)

    def curriculum(self, request: CurriculumRequest) -> CurriculumResult:
        """The epoch's curriculum (empty: the epoch trains on fresh random scenarios).

        Args:
            request: the epoch's frozen policy, its rollout pool, the method's state and the run's
                config.
        """
        from gc_lib.ga.stats import (
            search_stats,  # here: imports torch, and every command reads the method registry
        )
        from gc_lib.rl.interface import CurriculumResult

        return CurriculumResult(genomes=[], stats=search_stats())

    def train(self, request: TrainingRequest) -> TrainStats:
        """Train one epoch from ``request.previous`` into ``request.output``.

        Args:
            request: the epoch's curriculum, checkpoints and the run's config.
        """
        from gc_lib.rl.training import (
            train_epoch,  # here: imports torch, and every command reads the method registry
        )

        config, epoch = request.config, request.epoch
        schedule = training_schedule(config, epoch, request.curriculum)
        return train_epoch(
            config, epoch, schedule, request.previous, request.output, request.progress
        )

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.id!r})"


def training_schedule(config: RunConfig, epoch: int, curriculum: list[Genome]) -> ScenarioSchedule:
    """Which scenario each training episode of ``epoch`` plays (``ga.consumption``,
    ``ga.random_share``); fresh random scenarios when there is no curriculum.

    Args:
        config: the run's configuration.
        epoch: the epoch (its ``train``, ``order`` and ``mix`` streams).
        curriculum: the epoch's curriculum, realised (empty: none).
    """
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
