"""Policies as batch functions: ``policy(obs_batch) -> action_batch``.

Rollouts step many environments at once and call the policy once per step on the stacked
observations, so anything mapping an ``(n, obs_dim)`` array to an ``(n, act_dim)`` array is a
policy: an SB3 model (`SB3Policy`), an MLflow pyfunc model's ``predict``, or `RandomPolicy`.
"""

from __future__ import annotations

from typing import Protocol

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.base_class import BaseAlgorithm


class Policy(Protocol):
    """Maps a batch of observations to a batch of actions."""

    def __call__(self, observations: np.ndarray) -> np.ndarray: ...


class SB3Policy:
    """The deterministic (or stochastic) action of a Stable-Baselines3 model, batched."""

    def __init__(self, model: BaseAlgorithm, deterministic: bool = True) -> None:
        self.model = model
        self.deterministic = deterministic

    def __call__(self, observations: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            actions, _ = self.model.predict(observations, deterministic=self.deterministic)
        return np.asarray(actions)


class RandomPolicy:
    """Uniform random actions from a Box action space (the benchmark's raw-stepping baseline)."""

    def __init__(self, action_space: gym.spaces.Box, seed: int = 0) -> None:
        self.low = np.asarray(action_space.low, dtype=np.float32)
        self.high = np.asarray(action_space.high, dtype=np.float32)
        self.rng = np.random.default_rng(seed)

    def __call__(self, observations: np.ndarray) -> np.ndarray:
        shape = (len(observations), *self.low.shape)
        return self.rng.uniform(self.low, self.high, size=shape).astype(np.float32)
