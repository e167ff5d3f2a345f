"""What a method is asked to do each epoch, and what it returns: the interface every method
(`gc_lib.methods`) implements, GA-based or not.

An epoch is a search (`CurriculumRequest` -> `CurriculumResult`: the epoch's curriculum and how
it was found) and then training (`TrainingRequest` -> `schemas.results.TrainStats`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gc_lib.rl.policies import Policy
from gc_lib.rl.rollout import RolloutPool
from schemas import Genome
from schemas.config import RunConfig
from schemas.results import SearchStats

ProgressFn = Callable[[int, int], None]
"""Called as ``progress(done, total)`` (training steps of the epoch)."""
CheckpointResolver = Callable[[int], Path]
"""The checkpoint directory of a committed epoch of the run (the run store owns the layout)."""


@dataclass(frozen=True)
class IterationReport:
    """Progress of one search iteration (for logs and progress displays)."""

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
    checkpoint: CheckpointResolver | None = None
    """Where the run's committed epochs are (POET scores the previous epoch's agents)."""
    previous_curriculum: list[Genome] = field(default_factory=list)
    """The previous epoch's curriculum, realised (``ga.seed_population`` starts from it)."""
    stochastic_policy: Policy | None = None
    """The policy with its exploration noise (``ga.selection="learnability"`` rolls it out)."""


@dataclass
class TrainingRequest:
    """Everything a method needs to train one epoch."""

    config: RunConfig
    epoch: int
    curriculum: list[Genome]
    """The epoch's curriculum as training plays it (realised scenarios); empty: none."""
    state: dict[str, Any] | None
    """The method's search state after this epoch's search (POET's pairs)."""
    checkpoint: CheckpointResolver
    """Epoch -> checkpoint directory; training continues from ``checkpoint(epoch - 1)``."""
    output: Path
    """Checkpoint directory the trained agent(s) go to."""
    progress: ProgressFn | None = None

    @property
    def previous(self) -> Path:
        """The checkpoint training continues from (epoch - 1)."""
        return self.checkpoint(self.epoch - 1)
