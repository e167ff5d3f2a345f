"""Seed streams: every random choice of a run comes from ``(run seed, purpose, epoch)``.

Deriving each stream from a fixed key (not from a shared generator's state) makes an epoch
reproduce exactly whether the run went straight through or was resumed from a checkpoint.
Genome seeds for training and the GA lie in ``[0, 2**62)``; test-set seeds are ``2**62 + i``
and validation-set seeds ``2**62 + 2**61 + i``, so neither held-out set shares a seed with any
training or GA scenario, nor with the other. The promotion gates' scenarios lie above every
validation set (``2**62 + 2**61 + 2**60``): gate ``n`` has seeds ``GATE_SEED_BASE + n * 2**32 +
i``, its own stream, never a training, test, validation or other gate's scenario.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

SEED_SPACE = 2**62
"""Genome seeds drawn for training and the GA lie in [0, SEED_SPACE); test seeds above it."""

Purpose = Literal[
    "agent", "ga", "train", "evaluation", "adversary", "game", "order", "mix", "learnability"
]
_PURPOSE_CODE: dict[str, int] = {
    "agent": 1,
    "ga": 2,
    "train": 3,
    "evaluation": 4,
    "adversary": 5,
    "game": 6,
    "order": 7,
    "mix": 8,
    "learnability": 9,
}

TEST_SEED_BASE = SEED_SPACE
"""Test-set scenario ``i`` has seed ``TEST_SEED_BASE + i``."""
VALIDATION_SEED_BASE = SEED_SPACE + SEED_SPACE // 2
"""Validation-set scenario ``i`` has seed ``VALIDATION_SEED_BASE + i``: above the training seeds,
far from the test seeds (a test set would need 2**61 scenarios to reach it)."""


GATE_SEED_BASE = VALIDATION_SEED_BASE + SEED_SPACE // 4
"""Gate scenario ``i`` of gate stream ``n`` has seed ``GATE_SEED_BASE + n * GATE_STREAM + i``
(validation sets stay below it: they would need 2**60 scenarios to reach it)."""
GATE_STREAM = 2**32
"""Scenarios per gate stream (and the gap between streams)."""
GATE_STREAMS = (2**63 - 1 - GATE_SEED_BASE) // GATE_STREAM
"""How many gate streams fit below the largest genome seed."""


def gate_seed(stream_index: int, i: int) -> int:
    """The seed of scenario ``i`` of gate stream ``stream_index``.

    Args:
        stream_index: the gate stream, in ``[0, GATE_STREAMS)``.
        i: the scenario's index in the stream, in ``[0, GATE_STREAM)`` (ValueError outside either
            range).
    """
    if not 0 <= stream_index < GATE_STREAMS or not 0 <= i < GATE_STREAM:
        raise ValueError(f"no gate scenario {i} of stream {stream_index}")
    return GATE_SEED_BASE + stream_index * GATE_STREAM + i


def stream(run_seed: int, purpose: Purpose, epoch: int = 0) -> np.random.Generator:
    """The generator for one purpose of one epoch of a run.

    Args:
        run_seed: the run's seed.
        purpose: what the stream is for (each purpose its own stream).
        epoch: the epoch it serves (default 0).
    """
    return np.random.default_rng(np.random.SeedSequence([run_seed, _PURPOSE_CODE[purpose], epoch]))


def agent_seed(run_seed: int, epoch: int) -> int:
    """Seed for the agent's own randomness (torch, exploration) during ``epoch``.

    Args:
        run_seed: the run's seed.
        epoch: the epoch the agent trains in.
    """
    return int(stream(run_seed, "agent", epoch).integers(2**31 - 1))


def genome_seed(rng: np.random.Generator) -> int:
    """A fresh training / GA genome seed (below the test seeds).

    Args:
        rng: the stream to draw it from.
    """
    return int(rng.integers(SEED_SPACE))
