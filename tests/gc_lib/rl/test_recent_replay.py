"""Recency-weighted replay draws its share of each batch from the block's own transitions, leaves
SB3's sampling untouched at share 0 and outside the block, and reaches training via the config."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from gc_lib.benchmarks import make_env
from gc_lib.rl.agents import load_agent
from gc_lib.rl.recent_replay import recent_replay
from gc_lib.rl.scenarios import ScenarioSampler
from gc_lib.rl.schedules import CurriculumSchedule
from gc_lib.rl.training import fresh_agent, initial_checkpoint, train_epoch
from schemas.presets import build_config
from tests.agent_state import BACKENDS, same_weights


def _agent(backend: str, buffer_size: int):
    config = build_config(
        "lunar-lander",
        "smoke",
        overrides={"agent.backend": backend, "agent.buffer_size": buffer_size},
    )
    return fresh_agent(config, make_env("lunar-lander"), seed=0)


def _add(model, rewards: range) -> None:
    """One transition per reward (the reward numbers it), counted as the model's steps."""
    buffer = model.replay_buffer
    obs = np.zeros((1, *buffer.obs_shape), dtype=np.float32)
    action = np.zeros((1, buffer.action_dim), dtype=np.float32)
    for reward in rewards:
        buffer.add(obs, obs, action, np.array([reward]), np.array([False]), [{}])
        model.num_timesteps += 1


def _rewards(samples) -> np.ndarray:
    return np.asarray(samples.rewards).reshape(-1).round().astype(int)


@pytest.mark.parametrize("backend", BACKENDS)
def test_its_share_of_each_batch_comes_from_the_blocks_transitions(backend: str) -> None:
    model = _agent(backend, buffer_size=1000)
    _add(model, range(900))  # what earlier epochs played
    np.random.seed(0)
    with recent_replay(model, 1.0):
        before = _rewards(model.replay_buffer.sample(400))
        _add(model, range(900, 950))  # the epoch's play so far
        everything = _rewards(model.replay_buffer.sample(400))
    assert before.min() < 450 < before.max()  # nothing played yet: SB3's uniform batch
    assert everything.min() >= 900 and len(set(everything)) == 50  # only, and all, the new 50
    with recent_replay(model, 0.25):
        _add(model, range(950, 1100))  # wraps: the buffer's oldest 100 are overwritten
        batch = _rewards(model.replay_buffer.sample(4000))
        mixed = _rewards(model.replay_buffer.sample(8))
    recent = batch >= 950  # 150 of the buffer's 1000; 25 % drawn from them, then 75 % uniform
    assert recent.mean() == pytest.approx(0.25 + 0.75 * 0.15, abs=0.03)
    assert set(batch) >= set(range(950, 1100)) and batch.min() >= 100
    assert (mixed >= 950).sum() >= 2  # round(0.25 × 8), in shuffled positions
    assert "sample" not in vars(model.replay_buffer)  # the class's sampling again
    pickle.dumps(model.replay_buffer)  # and the buffer saves as before


@pytest.mark.parametrize("backend", BACKENDS)
def test_share_zero_is_sb3s_sampling_bit_for_bit(backend: str) -> None:
    batches = []
    for share in (0.0, 0.5):
        model = _agent(backend, buffer_size=1000)
        _add(model, range(300))
        with recent_replay(model, share):
            _add(model, range(300, 320))
            np.random.seed(5)
            inside = list(_rewards(model.replay_buffer.sample(64)))
        np.random.seed(5)
        batches.append((inside, list(_rewards(model.replay_buffer.sample(64)))))
    (zero, stock), (half, _) = batches
    assert zero == stock and half != stock
    out_of_range = r"recent_replay_share must be in \[0, 1\], got 1.5"
    with pytest.raises(ValueError, match=out_of_range), recent_replay(model, 1.5):
        pass


def test_the_config_field_trains_harder_on_the_epochs_play(tmp_path) -> None:
    """Through train_epoch: the share changes what the epoch learns and stays resume-safe."""
    overrides = {"steps_per_epoch": 200, "agent.backend": "sbx"}
    config = build_config("lunar-lander", "smoke", overrides=overrides)
    recent = config.model_copy(
        update={"agent": config.agent.model_copy(update={"recent_replay_share": 0.5})}
    )
    curriculum = [ScenarioSampler("lunar-lander").random(np.random.default_rng(6))]
    initial_checkpoint(config, tmp_path / "0")
    train_epoch(config, 1, CurriculumSchedule(curriculum), tmp_path / "0", tmp_path / "1")
    for out, run in (("uniform", config), ("a", recent), ("b", recent)):
        train_epoch(run, 2, CurriculumSchedule(curriculum), tmp_path / "1", tmp_path / out)
    uniform, a, b = (load_agent(config.agent, tmp_path / out) for out in ("uniform", "a", "b"))
    assert same_weights(a, b) and not same_weights(a, uniform)
    with pytest.raises(ValueError, match=r"agent\.recent_replay_share"):
        build_config("lunar-lander", "smoke", overrides={"agent.recent_replay_share": 2})
