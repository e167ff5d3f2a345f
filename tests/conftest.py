"""Shared fixtures: single-threaded torch, a competent reference lander, quiet Prefect."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.envs.box2d.lunar_lander import heuristic

import flows  # noqa: F401  (quiet Prefect defaults before Prefect is imported)
from gc_lib.system.threads import single_core

single_core()


class _ContinuousFlag:
    continuous = True


_ContinuousFlag.unwrapped = _ContinuousFlag  # heuristic() reads env.unwrapped.continuous


def heuristic_policy(observations: np.ndarray) -> np.ndarray:
    """gymnasium's hand-written LunarLander controller, batched: lands ~98% of stock scenarios."""
    return np.stack([heuristic(_ContinuousFlag, obs) for obs in observations]).astype(np.float32)


def zero_policy(observations: np.ndarray) -> np.ndarray:
    """Engines off: the lander free-falls and crashes."""
    return np.zeros((len(observations), 2), dtype=np.float32)


@pytest.fixture
def lander_heuristic():
    return heuristic_policy


@pytest.fixture
def engines_off():
    return zero_policy
