"""Recency-weighted replay: a share of every gradient batch drawn from the current epoch's play.

Not in the paper, whose agents replay uniformly from one buffer of everything they played. An
epoch's curriculum is then a few thousand of the hundreds of thousands of transitions a
batch is drawn from, and training on a found failure does not make the trained policy fail it
less than a failure of the same search it never played (`gcurriculum retest`,
docs/results.md). ``agent.recent_replay_share`` = s draws round(s × batch) of each batch
uniformly, with replacement, from the transitions added since the epoch's training began, and
the rest from the whole buffer as SB3 does; the two parts are shuffled together, so SBX's
fused updates (one sample cut into ``gradient_steps`` batches) give every batch its share in
expectation. The buffer's class, contents and checkpoint files are unchanged: only sampling,
and only while the epoch trains, so a run continued with another share reads the same files.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm


def recent_indices(buffer: ReplayBuffer, added: int, size: int) -> np.ndarray:
    """``size`` buffer positions drawn uniformly from the ``added`` newest transitions.

    Args:
        buffer: the replay buffer (one environment).
        added: how many of its newest transitions to draw from.
        size: how many positions to draw.
    """
    back = np.random.randint(0, added, size=size)
    return (buffer.pos - 1 - back) % buffer.buffer_size


@contextmanager
def recent_replay(model: OffPolicyAlgorithm, share: float) -> Iterator[None]:
    """Within the block, ``model`` samples ``share`` of each batch from the transitions it adds
    in the block (none yet: the whole batch uniform, as SB3 does). ``share`` 0 leaves
    sampling (and its random stream) exactly SB3's.

    Args:
        model: the agent, its buffer SB3's ``ReplayBuffer`` with one environment (ValueError
            otherwise, where ``share`` is above 0).
        share: the share of each batch from the block's transitions, in [0, 1] (ValueError outside).
    """
    if not 0.0 <= share <= 1.0:
        raise ValueError(f"recent_replay_share must be in [0, 1], got {share}")
    buffer = model.replay_buffer
    if share == 0.0 or buffer is None:
        yield
        return
    if not isinstance(buffer, ReplayBuffer) or buffer.optimize_memory_usage or buffer.n_envs != 1:
        raise ValueError(
            "recent_replay_share needs SB3's ReplayBuffer with one environment and "
            f"optimize_memory_usage off, not {type(buffer).__name__}"
        )
    first = model.num_timesteps

    def sample(batch_size: int, env: Any = None) -> Any:
        filled = buffer.buffer_size if buffer.full else buffer.pos
        added = min(model.num_timesteps - first, filled)
        recent = round(share * batch_size) if added > 0 else 0
        uniform = np.random.randint(0, filled, size=batch_size - recent)
        batch = np.concatenate([recent_indices(buffer, added, recent), uniform])
        return buffer._get_samples(np.random.permutation(batch), env=env)

    buffer.sample = sample  # type: ignore[method-assign]
    try:
        yield
    finally:
        del buffer.sample  # the class's method again: no checkpoint holds the closure
