"""Seed streams: every random choice of a run comes from ``(run seed, purpose, epoch)``.

Deriving each stream from a fixed key (not from a shared generator's state) makes an epoch
reproduce exactly whether the run went straight through or was resumed from a checkpoint.
Genome seeds for training and the GA lie in ``[0, 2**62)``; test-set seeds are ``2**62 + i``,
so the held-out test set never shares a seed with any training or GA scenario.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from gc_lib.benchmarks.scenario_env import SEED_SPACE

Purpose = Literal["agent", "ga", "train", "evaluation", "adversary", "game", "order"]
_PURPOSE_CODE: dict[str, int] = {
    "agent": 1,
    "ga": 2,
    "train": 3,
    "evaluation": 4,
    "adversary": 5,
    "game": 6,
    "order": 7,
}

TEST_SEED_BASE = SEED_SPACE
"""Test-set scenario ``i`` has seed ``TEST_SEED_BASE + i``."""


def stream(run_seed: int, purpose: Purpose, epoch: int = 0) -> np.random.Generator:
    """The generator for one purpose of one epoch of a run."""
    return np.random.default_rng(np.random.SeedSequence([run_seed, _PURPOSE_CODE[purpose], epoch]))


def agent_seed(run_seed: int, epoch: int) -> int:
    """Seed for the agent's own randomness (torch, exploration) during ``epoch``."""
    return int(stream(run_seed, "agent", epoch).integers(2**31 - 1))


def genome_seed(rng: np.random.Generator) -> int:
    """A fresh training / GA genome seed (below the test seeds)."""
    return int(rng.integers(SEED_SPACE))
