"""Policies as batch functions: ``policy(obs_batch) -> action_batch``.

Rollouts step many environments at once and call the policy once per step on the stacked
observations, so anything mapping an ``(n, obs_dim)`` array to an ``(n, act_dim)`` array is a
policy: an SB3 or SBX model (`SB3Policy`), an MLflow pyfunc model's ``predict``, or a plain
function (the benchmarks' hand-written controllers).

Rollouts and replays call a policy through `act`, always on blocks of exactly `POLICY_ROWS`
rows. A network's action for an observation can differ in its last bits with the shape of the
batch it is computed in (XLA picks kernels by shape: up to 2e-6 between a batch of 1-64 rows and
one of 128 for a trained [400, 300] SBX policy, ``perf/batch_invariance.py``), and
LunarLander amplifies such a difference into another episode; at one fixed shape the action
depends on the observation alone (other rows and their order change nothing, measured there).
So a scenario plays the same in a GA population, in an evaluation, in a one-environment replay
or its render, whatever else runs beside it. One shape is also one compilation of a jitted
policy. A policy that computes each row from that row alone, in plain Python or NumPy (a
hand-written controller, marked with `gc_lib.benchmarks.row_policy.row_by_row`), has no such
dependence: `act` calls it on the rows as given, where padding would only multiply its work (a
128-row block for each step of a one-environment replay; ~10x the controller's calls in a GA's
shrinking batches).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
import torch
from stable_baselines3.common.base_class import BaseAlgorithm

from gc_lib.benchmarks.row_policy import is_row_by_row


class Policy(Protocol):
    """Maps a batch of observations to a batch of actions."""

    def __call__(self, observations: np.ndarray) -> np.ndarray: ...


POLICY_ROWS = 128
"""The one batch shape policies are called on in rollouts and replays."""


def act(policy: Policy, observations: np.ndarray) -> np.ndarray:
    """``policy``'s actions for ``observations``, computed in blocks of `POLICY_ROWS` rows (a
    short block padded with copies of its first row), or in one call on the rows as given for
    a `row_by_row` policy; one action per observation.

    Args:
        policy: the batch policy.
        observations: the observations, one row each (not empty: ValueError).
    """
    rows = len(observations)
    if rows == 0:
        raise ValueError("act: no observations")
    if is_row_by_row(policy):
        return np.asarray(policy(observations))
    actions = []
    for start in range(0, rows, POLICY_ROWS):
        block = observations[start : start + POLICY_ROWS]
        short = POLICY_ROWS - len(block)
        if short:
            block = np.concatenate([block, np.repeat(block[:1], short, axis=0)])
        actions.append(np.asarray(policy(block))[: POLICY_ROWS - short])
    return actions[0] if len(actions) == 1 else np.concatenate(actions)


class SB3Policy:
    """The deterministic (or stochastic) action of a Stable-Baselines3 model, batched.

    Args:
        model: an SB3 or SBX agent.
        deterministic: its deterministic action (False: sampled, with its exploration noise).
    """

    def __init__(self, model: BaseAlgorithm, deterministic: bool = True) -> None:
        self.model = model
        self.deterministic = deterministic

    def __call__(self, observations: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            actions, _ = self.model.predict(observations, deterministic=self.deterministic)
        return np.asarray(actions)
