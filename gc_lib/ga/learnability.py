"""Learnability of a scenario: how often the current policy, exploring, still solves it.

Sampling For Learnability (Rutherford et al., 2024) ranks training levels by ``p (1 - p)``,
``p`` the agent's success probability on the level: highest for levels it solves about half
the time, zero for levels it always solves or never solves. Here every candidate is a failure
of the frozen, deterministic policy; ``p`` is estimated from a few episodes of the stochastic
(exploring) policy, so ``p (1 - p) > 0`` marks failures the agent can still learn from and
``p = 0`` those it cannot solve even by chance.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from gc_lib.rl.policies import Policy
from gc_lib.rl.rollout import RolloutPool
from schemas import Genome


def success_probabilities(
    pool: RolloutPool,
    policy: Policy,
    genomes: Sequence[Genome],
    rollouts: int,
    rng: np.random.Generator,
) -> list[float]:
    """Share of ``rollouts`` episodes of ``policy`` on each genome that did not fail.

    The policy's sampling noise (torch's generator) is seeded from ``rng`` first, so the
    estimate is reproducible.

    Args:
        pool: the environments the policy plays in.
        policy: the policy, exploring (its sampling noise is what can solve a failure).
        genomes: the scenarios to estimate ``p`` on.
        rollouts: episodes per genome (ValueError below 1).
        rng: seeds torch's generator.
    """
    if rollouts < 1:
        raise ValueError(f"rollouts must be >= 1, got {rollouts}")
    if not genomes:
        return []
    torch.manual_seed(int(rng.integers(2**31 - 1)))
    repeated = [g for g in genomes for _ in range(rollouts)]
    results = pool.run(repeated, policy)
    failed = np.array([r.failed for r in results], dtype=np.float64).reshape(len(genomes), -1)
    return (1.0 - failed.mean(axis=1)).tolist()
