"""Every method starts training the same way: with ``agent.warmup_actions=heuristic`` the
first ``learning_starts`` actions of the protagonist are the hand-written lander's, whatever
else the method does in its epoch (adversaries, POET's pairs, environment search).

Each method runs its real epoch 0 and epoch 1 (search, then training) through its method object,
as the pipeline calls it; the trained protagonist's replay buffer is then read back."""

from __future__ import annotations

import numpy as np
import pytest

from gc_lib.benchmarks.lunar_lander import heuristic_actions
from gc_lib.methods.registry import configure, get_method, method_ids
from gc_lib.rl.agents import load_agent
from gc_lib.rl.interface import CurriculumRequest, TrainingRequest
from gc_lib.rl.policies import SB3Policy
from gc_lib.rl.rollout import RolloutPool

LEARNING_STARTS = 60
STEPS = 90


@pytest.mark.parametrize("method_id", method_ids())
def test_the_first_learning_starts_actions_are_the_controllers(tmp_path, method_id) -> None:
    overrides = {
        "agent.warmup_actions": "heuristic",
        "agent.learning_starts": LEARNING_STARTS,
        "steps_per_epoch": STEPS,
        "env.max_episode_steps": 40,
        "ga.max_iterations": 1,
    }
    config = configure("lunar-lander", "smoke", method=method_id, seed=3, overrides=overrides)
    method = get_method(method_id)
    checkpoint = lambda epoch: tmp_path / str(epoch)  # noqa: E731
    method.initial_checkpoint(config, checkpoint(0))
    untrained = SB3Policy(load_agent(config.agent, checkpoint(0)))
    with RolloutPool(config.benchmark, 8) as pool:
        request = CurriculumRequest(config, 1, untrained, pool, checkpoint=checkpoint)
        result = method.curriculum(request)
    curriculum = result.realised or result.genomes
    method.train(TrainingRequest(config, 1, curriculum, result.state, checkpoint, checkpoint(1)))

    buffer = load_agent(config.agent, checkpoint(1), with_buffer=True).replay_buffer
    observations, actions = buffer.observations[:, 0], buffer.actions[:, 0]
    controller = np.clip(heuristic_actions(observations), -1, 1)
    warmup = slice(0, LEARNING_STARTS)
    assert np.allclose(actions[warmup], controller[warmup], atol=1e-6), method_id
    # and only those: the agent's own (untrained) actions follow
    assert buffer.pos > LEARNING_STARTS, method_id
    learnt = slice(LEARNING_STARTS, buffer.pos)
    assert not np.allclose(actions[learnt], controller[learnt], atol=1e-3), method_id
