"""LunarLander with engine failure: gymnasium's continuous LunarLander (v3) plus a motor failure.

Scenario (all drawn from the genome, in this order, 17 genes for a full scenario):

1. the stock environment's own draws, unchanged: 12 terrain heights ``uniform(0, H/2)`` and
   the initial push ``uniform(-1000, 1000)`` in x and y;
2. the failure: its timestep ``integers(0, 400)``, the motor ``integers(0, 3)`` (0 main
   engine, 1 left thruster, 2 right thruster) and its severity ``uniform(0.6, 1.0)``: from the
   failure step on, that motor delivers at most this fraction of its nominal power (the paper:
   "the throttle of the affected rocket motor is limited to 60 - 100% of the nominal power").

Engine dispersion stays per-step noise on the episode's noise stream.

Failure (``info["failure"]``), decided when the episode ends:

- ``crashed``: the lander's body touched the ground (stock ``game_over``);
- ``out_of_bounds``: it left the screen sideways (``|x| >= 1``);
- ``timeout``: it had not come to rest after ``max_episode_steps`` steps (default 1000).

Success (``landed``) is the stock +100 condition: the lander came to rest (Box2D put it to
sleep) anywhere on the ground, on or off the pad; the stock reward already penalises distance
from the pad.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.envs.box2d.lunar_lander import LunarLander, heuristic

from gc_lib.benchmarks.row_policy import row_by_row
from gc_lib.benchmarks.scenario_env import ActuatorFailure, ScenarioMixin


@row_by_row
def heuristic_actions(observations: np.ndarray) -> np.ndarray:
    """gymnasium's hand-written lander controller (continuous), batched: it lands about 98 % of
    stock scenarios, fewer once an engine fails. The benchmark's demonstrator
    (``agent.warmup_actions="heuristic"``).

    Args:
        observations: a batch of observations, one row each.
    """
    return np.stack([heuristic(_Continuous, obs) for obs in observations]).astype(np.float32)


class _Continuous:
    """What ``heuristic`` reads of an environment: that its actions are continuous."""

    continuous = True


_Continuous.unwrapped = _Continuous  # type: ignore[attr-defined]

FAILURE_STEP_RANGE = (0, 400)
"""Failure timestep is drawn in [0, 400): a stock landing takes roughly 150 to 400 steps."""
FAILURE_MOTORS = ("main_engine", "left_thruster", "right_thruster")
SEVERITY_RANGE = (0.6, 1.0)
DEFAULT_MAX_EPISODE_STEPS = 1000
GENES_PER_SCENARIO = 17


class LunarLanderFailure(ScenarioMixin, LunarLander):
    """Continuous LunarLander whose terrain, initial push and motor failure come from a genome.

    Args:
        render_mode: gymnasium's render mode (None: no rendering).
        max_episode_steps: the step budget of an episode (a ``timeout`` past it).
    """

    benchmark_id = "lunar-lander"
    metadata = LunarLander.metadata
    SUCCESS_OUTCOMES = frozenset({"landed"})

    def __init__(
        self,
        render_mode: str | None = None,
        max_episode_steps: int = DEFAULT_MAX_EPISODE_STEPS,
    ) -> None:
        super().__init__(render_mode=render_mode, continuous=True)
        self._init_scenario(max_episode_steps)
        self.failure = ActuatorFailure(step=0, index=0, severity=1.0)

    @property
    def failure_step(self) -> int:
        return self.failure.step

    @property
    def failure_motor(self) -> int:
        return self.failure.index

    @property
    def failure_severity(self) -> float:
        return self.failure.severity

    def _draw_extra_scenario(self) -> dict[str, Any]:
        self.failure = ActuatorFailure.draw(
            self.tape, FAILURE_STEP_RANGE, len(FAILURE_MOTORS), SEVERITY_RANGE
        )
        return self.failure.info("motor", FAILURE_MOTORS)

    def _limit(self, action: np.ndarray) -> np.ndarray:
        """Cap the failed motor's power at ``failure_severity`` of nominal.

        In the continuous stock env the main engine's power is ``(a0 + 1) / 2`` in [0.5, 1] when
        ``a0 > 0``, a side thruster's is ``|a1|`` clipped to [0.5, 1] when ``|a1| > 0.5``. Since the
        severity is >= 0.6 the capped motor still fires; only its power (and fuel) is lower.
        """
        a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        s = self.failure.severity
        motor = self.failure.index
        if motor == 0:
            if a[0] > 0.0:
                a[0] = min(a[0], 2.0 * s - 1.0)
        elif (motor == 1 and a[1] < -0.5) or (motor == 2 and a[1] > 0.5):
            a[1] = np.sign(a[1]) * min(abs(a[1]), s)
        return a

    def _transform_action(self, action: np.ndarray, t: int) -> np.ndarray:
        return self._limit(action) if t >= self.failure.step else action

    def body_weight(self) -> float:
        mass = self.lander.mass + sum(leg.mass for leg in self.legs)
        return float(mass * abs(self.world.gravity[1]))

    def _apply_force(self, force: np.ndarray) -> None:
        self.lander.ApplyForceToCenter((float(force[0]), float(force[1])), True)

    def _outcome(self, obs: np.ndarray, terminated: bool, info: dict[str, Any]) -> str:
        if self.game_over:
            return "crashed"
        if abs(obs[0]) >= 1.0:
            return "out_of_bounds"
        return "landed"
