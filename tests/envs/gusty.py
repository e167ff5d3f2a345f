"""A 1-D cart that must stay near the origin; a gust of wind at step 3 (a scenario draw during
an episode), and its failure in ``info``. Registered as ``tests.envs.gusty:Gusty-v0``."""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numpy as np


class Gusty(gym.Env):
    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}

    def __init__(self, render_mode: str | None = None) -> None:
        self.observation_space = gym.spaces.Box(-10.0, 10.0, shape=(2,), dtype=np.float64)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.state = np.zeros(2)
        self.t = 0
        self.gust = 0.0

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.state = np.array([self.np_random.uniform(-0.5, 0.5), 0.0])
        self.t = 0
        self.gust = 0.0
        return self.state.copy(), {}

    def step(self, action: Any):
        if self.t == 3:
            self.gust = float(self.np_random.uniform(-2.0, 2.0))  # the scenario's second draw
        noise = float(self.np_random.normal(0.0, 0.01))  # per-step noise, not scenario
        x, v = self.state
        v = v + 0.1 * (float(np.asarray(action)[0]) + (self.gust if self.t == 3 else 0.0)) + noise
        x = x + 0.1 * v
        self.state = np.array([x, v])
        self.t += 1
        out = abs(x) > 1.0
        return self.state.copy(), -abs(x), bool(out), False, {"out_of_range": out}


class Exotic(Gusty):
    """Draws its start with a Generator method the gene tape does not provide."""

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.state = np.array([self.np_random.exponential(0.1), 0.0])
        return self.state.copy(), {}


def far_from_home(
    *, info: dict, episode_return: float, terminated: bool, truncated: bool, length: int
) -> bool:
    """A failure function: the episode lost more than 5 in total."""
    return episode_return < -5.0


gym.register("Gusty-v0", entry_point=Gusty, max_episode_steps=20)
gym.register("Exotic-v0", entry_point=Exotic, max_episode_steps=20)
