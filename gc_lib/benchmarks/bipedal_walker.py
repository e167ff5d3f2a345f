"""BipedalWalker benchmarks: the Hardcore obstacle course as a genome, and a fixed course with
an actuator failure.

**BipedalWalkerHardcore** (``bipedal-walker-hardcore``): gymnasium's BipedalWalker (v3) in
hardcore mode. The genome holds the obstacle course in course order: every draw the stock
terrain generator makes to choose a segment — a segment length ``integers(5, 10)``, the
obstacle type ``integers(1, 4)`` (stump, stairs, pit), that obstacle's sizes (stump
``integers(1, 3)``; pit ``integers(3, 5)``; stairs: direction ``random() > 0.5``, width
``integers(4, 5)``, steps ``integers(3, 5)``), then the length of the grass after it
``integers(5, 10)`` — so genomes vary in length with the course (about 50–70 genes for a full
stock course). As in the stock generator, the length drawn just before an obstacle is
overwritten by the obstacle's own size; it is still a gene, exactly as it is still a draw.
Grass roughness (``uniform(-1, 1)`` per terrain step), clouds and the initial push
(``uniform(-5, 5)``) are cosmetic or per-episode noise: they come from the genome seed's noise
stream, not from the genes (otherwise ~180 roughness genes would drown the ~60 that shape the
course). The course of a stock seed and of the empty genome of that seed therefore differ (the
stock env draws both from one stream); their distributions are the same.

**BipedalWalkerSystem** (``bipedal-walker-system``): the same walker in hardcore mode on ONE
fixed course for every scenario — the hardcore course of the empty genome of seed
``COURSE_SEED`` (grass roughness and initial push included, so the terrain is identical) — with
an actuator failure from the genome: at step ``integers(0, 1000)`` servo ``integers(0, 4)``
(hip 1, knee 1, hip 2, knee 2) can deliver at most ``uniform(0.6, 1.0)`` of its torque.

Outcomes: ``finished`` (reached the end of the course: success), ``fell`` (the hull touched the
ground, stock ``game_over``), ``out_of_bounds`` (walked back off the start), ``timeout`` (not at
the end within ``max_episode_steps``, 2000 as the stock hardcore time limit).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.envs.box2d.bipedal_walker import BipedalWalker

from gc_lib.benchmarks.scenario_env import ActuatorFailure, ScenarioMixin
from gc_lib.genome.tape import GeneTape, TapeGenerator, noise_stream

DEFAULT_MAX_EPISODE_STEPS = 2000
COURSE_SEED = 0
"""Seed of BipedalWalkerSystem's fixed course (the stock hardcore course of this seed)."""
SYSTEM_FAILURE_STEP_RANGE = (0, 1000)
SERVOS = ("hip_1", "knee_1", "hip_2", "knee_2")
SYSTEM_SEVERITY_RANGE = (0.6, 1.0)


class CourseGenerator:
    """``np_random`` while the stock reset builds the course.

    The stock generator draws course choices with ``integers`` and ``random`` and noise
    (grass roughness, clouds, the initial push) with ``uniform``; this routes the former to the
    course stream and the latter to the noise stream.

    Args:
        course: the stream of the course's choices (``integers``, ``random``).
        noise: the stream of its noise (``uniform``).
    """

    def __init__(self, course: TapeGenerator, noise: np.random.Generator) -> None:
        self.course = course
        self.noise = noise

    def integers(self, *args: Any, **kwargs: Any) -> Any:
        """A course choice: ``course.integers``.

        Args:
            *args: as ``numpy.random.Generator.integers``'s.
            **kwargs: likewise.
        """
        return self.course.integers(*args, **kwargs)

    def random(self, *args: Any, **kwargs: Any) -> Any:
        """A course choice: ``course.random``.

        Args:
            *args: as ``numpy.random.Generator.random``'s.
            **kwargs: likewise.
        """
        return self.course.random(*args, **kwargs)

    def uniform(self, *args: Any, **kwargs: Any) -> Any:
        """Noise: ``noise.uniform``.

        Args:
            *args: as ``numpy.random.Generator.uniform``'s.
            **kwargs: likewise.
        """
        return self.noise.uniform(*args, **kwargs)


class _Walker(ScenarioMixin, BipedalWalker):
    metadata = BipedalWalker.metadata
    SUCCESS_OUTCOMES = frozenset({"finished"})

    def __init__(
        self, render_mode: str | None = None, max_episode_steps: int = DEFAULT_MAX_EPISODE_STEPS
    ) -> None:
        super().__init__(render_mode=render_mode, hardcore=True)
        self._init_scenario(max_episode_steps)

    def _outcome(self, obs: np.ndarray, terminated: bool, info: dict[str, Any]) -> str:
        if self.game_over:
            return "fell"
        if self.hull.position[0] < 0:
            return "out_of_bounds"
        return "finished"

    def body_weight(self) -> float:
        mass = self.hull.mass + sum(leg.mass for leg in self.legs)
        return float(mass * abs(self.world.gravity[1]))

    def _apply_force(self, force: np.ndarray) -> None:
        self.hull.ApplyForceToCenter((float(force[0]), float(force[1])), True)

    @property
    def course(self) -> list[tuple[float, float]]:
        """The terrain's (x, y) profile: what a course looks like to compare two scenarios."""
        return list(zip(self.terrain_x, self.terrain_y, strict=True))


class BipedalWalkerHardcoreScenario(_Walker):
    """BipedalWalkerHardcore whose obstacle course comes from the genome."""

    benchmark_id = "bipedal-walker-hardcore"

    def _scenario_generator(self) -> CourseGenerator:
        return CourseGenerator(TapeGenerator(self.tape), self._np_random)


class BipedalWalkerSystemFailure(_Walker):
    """BipedalWalkerHardcore on a fixed course with a genome-chosen servo failure.

    Args:
        render_mode: gymnasium's render mode (None: no rendering).
        max_episode_steps: the step budget of an episode (a ``timeout`` past it).
    """

    benchmark_id = "bipedal-walker-system"

    def __init__(
        self, render_mode: str | None = None, max_episode_steps: int = DEFAULT_MAX_EPISODE_STEPS
    ) -> None:
        super().__init__(render_mode=render_mode, max_episode_steps=max_episode_steps)
        self.failure = ActuatorFailure(step=0, index=0, severity=1.0)

    def _scenario_generator(self) -> CourseGenerator:
        # The course, its roughness and the initial push: the same for every scenario.
        course = TapeGenerator(GeneTape((), COURSE_SEED))
        return CourseGenerator(course, noise_stream(COURSE_SEED))

    def _draw_extra_scenario(self) -> dict[str, Any]:
        self.failure = ActuatorFailure.draw(
            self.tape, SYSTEM_FAILURE_STEP_RANGE, len(SERVOS), SYSTEM_SEVERITY_RANGE
        )
        return self.failure.info("servo", SERVOS)

    def _transform_action(self, action: np.ndarray, t: int) -> np.ndarray:
        return self.failure.cap(action) if t >= self.failure.step else action
