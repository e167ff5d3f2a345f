"""Shared fixtures: single-threaded torch, a competent reference lander, quiet Prefect."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import flows  # noqa: F401  (quiet Prefect defaults before Prefect is imported)
from gc_lib.benchmarks.lunar_lander import heuristic_actions as heuristic_policy
from tests.fixtures import mlflow_store, prefect_server  # noqa: F401  (fixtures for the suite)

torch.set_num_threads(1)  # as every run; a CPU of its own comes with the first task


def zero_policy(observations: np.ndarray) -> np.ndarray:
    """Engines off: the lander free-falls and crashes."""
    return np.zeros((len(observations), 2), dtype=np.float32)


@pytest.fixture
def lander_heuristic():
    return heuristic_policy


@pytest.fixture
def engines_off():
    return zero_policy
