"""Scenario schedules: which genome the training environment plays next.

`ScheduledScenarios` wraps a benchmark environment so that every episode the RL algorithm
starts (SB3 calls ``reset()`` without options) plays the schedule's next genome. It also
records what training saw: episodes, failures, returns, which curriculum scenarios were played
(`CurriculumSchedule.coverage`) and the genetic distance between the realised scenarios of
consecutive episodes (the paper's "mean genetic distance", measured "every time a new example
is loaded during training").

A scenario counts as played once its episode has taken a step: SB3 resets the environment
right after the last step of an epoch, and that scenario is not played in this epoch.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import Any, Protocol

import gymnasium as gym
import numpy as np

from gc_lib.genome.distance import gene_distance
from gc_lib.genome.tape import GeneTape
from gc_lib.rl.scenarios import ScenarioSampler
from schemas import Genome


class ScenarioSchedule(Protocol):
    def next(self) -> Genome:
        """The scenario of the next episode."""
        ...

    def started(self) -> None:
        """The scenario last returned by `next` took its first step."""
        ...


class CurriculumSchedule:
    """A curriculum's genomes, one per episode, in ``order`` (default: as given), cycling.

    Args:
        genomes: the curriculum (not empty: ValueError).
        order: a permutation of its indices, the order they are served in (None: as given).
    """

    def __init__(self, genomes: Sequence[Genome], order: Sequence[int] | None = None) -> None:
        if not genomes:
            raise ValueError("a curriculum schedule needs at least one genome")
        self.genomes = list(genomes)
        self.order = list(range(len(genomes))) if order is None else [int(i) for i in order]
        if sorted(self.order) != list(range(len(genomes))):
            raise ValueError("order must be a permutation of the curriculum's indices")
        self._served = 0
        self._last = -1
        self._played: set[int] = set()

    def next(self) -> Genome:
        self._last = self.order[self._served % len(self.order)]
        self._served += 1
        return self.genomes[self._last]

    def started(self) -> None:
        self._played.add(self._last)

    @property
    def played(self) -> set[int]:
        """Indices (into the curriculum) of the scenarios played so far."""
        return set(self._played)

    @property
    def coverage(self) -> float:
        """Share of the curriculum's scenarios played so far."""
        return len(self._played) / len(self.genomes)


class RandomSchedule:
    """A fresh random scenario of the benchmark every episode (the ``base`` method).

    Args:
        sampler: draws the scenarios.
        rng: draws their seeds.
    """

    def __init__(self, sampler: ScenarioSampler, rng: np.random.Generator) -> None:
        self.sampler = sampler
        self.rng = rng

    def next(self) -> Genome:
        return self.sampler.random(self.rng)

    def started(self) -> None:
        pass


class MixedSchedule:
    """Each episode a fresh random scenario with probability ``share``, else the curriculum's
    next one (prioritized level replay's mix of new and replayed levels).

    Args:
        curriculum: the curriculum's schedule.
        fresh: the random scenarios' schedule.
        share: the chance of a fresh scenario, in [0, 1) (ValueError outside).
        rng: draws the choice each episode.
    """

    def __init__(
        self,
        curriculum: CurriculumSchedule,
        fresh: RandomSchedule,
        share: float,
        rng: np.random.Generator,
    ) -> None:
        if not 0.0 <= share < 1.0:
            raise ValueError(f"share must lie in [0, 1), got {share}")
        self.curriculum = curriculum
        self.fresh = fresh
        self.share = share
        self.rng = rng
        self.random_episodes = 0
        self._from_fresh = False

    def next(self) -> Genome:
        self._from_fresh = bool(self.rng.random() < self.share)
        return self.fresh.next() if self._from_fresh else self.curriculum.next()

    def started(self) -> None:
        if self._from_fresh:
            self.random_episodes += 1
        else:
            self.curriculum.started()


def curriculum_of(schedule: ScenarioSchedule) -> CurriculumSchedule | None:
    """The curriculum a schedule plays from, if any.

    Args:
        schedule: a schedule (a `CurriculumSchedule`, a `MixedSchedule`'s curriculum, else None).
    """
    if isinstance(schedule, CurriculumSchedule):
        return schedule
    if isinstance(schedule, MixedSchedule):
        return schedule.curriculum
    return None


class ScheduledScenarios(gym.Wrapper):
    """Plays one scheduled genome per episode; keeps training-side statistics.

    Args:
        env: a scenario environment (reset with ``options={"genome": ...}``).
        schedule: gives each episode's genome.
    """

    def __init__(self, env: gym.Env, schedule: ScenarioSchedule) -> None:
        super().__init__(env)
        self.schedule = schedule
        self.episodes = 0
        self.failures = 0
        self.returns: list[float] = []
        self._tapes: list[GeneTape] = []
        self._fresh = False
        self._return = 0.0

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        # ``seed`` (SB3 passes one after set_random_seed) is ignored: the genome is the scenario.
        """The schedule's next genome, played (gymnasium's ``Env.reset``).

        Args:
            seed: ignored: the genome is the scenario (SB3 passes one after ``set_random_seed``).
            options: ignored: the schedule says the genome.
        """
        genome = self.schedule.next()
        self._fresh = True
        self._return = 0.0
        return self.env.reset(options={"genome": genome})

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """The environment's step, counted in the training statistics (gymnasium's ``Env.step``).

        Args:
            action: the agent's action.
        """
        if self._fresh:
            self._fresh = False
            self.schedule.started()
            self._tapes.append(self.env.tape)  # type: ignore[attr-defined]
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._return += float(reward)
        if terminated or truncated:
            self.episodes += 1
            self.failures += int(bool(info.get("failure", False)))
            self.returns.append(self._return)
        return obs, reward, terminated, truncated, info

    @property
    def played(self) -> int:
        """Episodes that took at least one step (the last may be unfinished)."""
        return len(self._tapes)

    @property
    def mean_genetic_distance(self) -> float:
        """Mean distance between the realised scenarios of consecutive played episodes."""
        if len(self._tapes) < 2:
            return 0.0
        realised = [tape.recorded() for tape in self._tapes]
        return float(np.mean([gene_distance(a, b) for a, b in itertools.pairwise(realised)]))

    @property
    def coverage(self) -> float | None:
        curriculum = curriculum_of(self.schedule)
        return None if curriculum is None else curriculum.coverage

    @property
    def random_episodes(self) -> int:
        """Played episodes that drew a fresh random scenario instead of the curriculum's."""
        schedule = self.schedule
        return schedule.random_episodes if isinstance(schedule, MixedSchedule) else 0
