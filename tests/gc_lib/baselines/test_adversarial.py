"""The adversarial baselines' mechanisms: PR-MDP takeovers, NR-MDP mixing, RARL forces."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from gc_lib.baselines.adversarial import AdversaryGame, AgainstAdversary, AsAdversary
from gc_lib.benchmarks import make_env
from gc_lib.methods.registry import configure, get_method
from gc_lib.rl.agents import load_agent
from gc_lib.rl.checkpoint_files import ADVERSARY
from gc_lib.rl.interface import TrainingRequest
from gc_lib.rl.scenarios import ScenarioSampler
from schemas import Genome


def test_pr_mdp_takes_over_with_probability_alpha() -> None:
    game = AdversaryGame(make_env("lunar-lander"), "probabilistic", 0.3, np.random.default_rng(0))
    agent, adversary = np.array([0.5, -0.5]), np.array([-1.0, 1.0])
    executed = [game.executed_action(agent, adversary) for _ in range(5000)]
    takeovers = sum(np.array_equal(e, adversary) for e in executed)
    assert all(np.array_equal(e, adversary) or np.array_equal(e, agent) for e in executed)
    assert takeovers == game.takeovers
    assert stats.binomtest(takeovers, 5000, 0.3).pvalue > 1e-3


def test_nr_mdp_mixes_exactly() -> None:
    game = AdversaryGame(make_env("hopper"), "noisy", 0.05, np.random.default_rng(0))
    agent, adversary = np.array([0.2, -0.4, 1.0]), np.array([1.0, 1.0, -1.0])
    assert np.allclose(game.executed_action(agent, adversary), 0.95 * agent + 0.05 * adversary)


def _vertical_speed_after(force_fraction: float, steps: int = 20) -> float:
    env = make_env("lunar-lander")
    env.reset(options={"genome": Genome(benchmark="lunar-lander", seed=0, genes=(0.5,) * 17)})
    game = AdversaryGame(env, "force", 1.0, np.random.default_rng(0))
    for _ in range(steps):
        executed = game.executed_action(np.array([-1.0, 0.0]), np.array([0.0, force_fraction]))
        obs, *_ = env.step(executed)
    return float(obs[3])


def test_rarl_force_reaches_the_box2d_simulator() -> None:
    falling, held = _vertical_speed_after(0.0), _vertical_speed_after(1.0)
    assert falling < held - 0.3  # an upward force of the lander's weight cancels gravity
    assert _vertical_speed_after(-1.0) < falling - 0.3


def test_rarl_force_reaches_mujoco_and_is_cleared_after_the_step() -> None:
    def forward_speed(push: float) -> float:
        env = make_env("hopper")
        env.reset(seed=0)
        for _ in range(5):
            env.set_disturbance(np.array([push * env.body_weight(), 0.0]))
            env.step(np.zeros(3))
            assert not env.data.xfrc_applied.any()
        return float(env.data.qvel[0])

    assert forward_speed(0.5) > forward_speed(0.0) + 0.2


def test_adversary_env_negates_reward_and_has_a_force_action_space() -> None:
    env = make_env("lunar-lander")
    game = AdversaryGame(env, "force", 0.1, np.random.default_rng(0))
    as_adversary = AsAdversary(env, game, lambda obs: np.zeros((len(obs), 2), np.float32))
    assert as_adversary.action_space.shape == (2,)
    as_adversary.reset(seed=3)
    _, reward, *_ = as_adversary.step(np.zeros(2, np.float32))
    reference = make_env("lunar-lander")
    reference.reset(seed=3)
    _, stock_reward, *_ = reference.step(np.zeros(2))
    assert reward == pytest.approx(-stock_reward)


def test_against_adversary_steps_with_the_frozen_adversary() -> None:
    env = make_env("lunar-lander")
    game = AdversaryGame(env, "noisy", 0.5, np.random.default_rng(0))
    seen: list[np.ndarray] = []

    def adversary(obs: np.ndarray) -> np.ndarray:
        seen.append(obs.copy())
        return np.ones((len(obs), 2), np.float32)

    wrapped = AgainstAdversary(env, game, adversary)
    first, _ = wrapped.reset(seed=1)
    second, *_ = wrapped.step(np.zeros(2, np.float32))
    wrapped.step(np.zeros(2, np.float32))
    assert np.array_equal(seen[0][0], first) and np.array_equal(seen[1][0], second)


@pytest.mark.parametrize("method", ["rarl", "rararl", "pr-mdp", "nr-mdp"])
def test_adversarial_epoch_trains_both_players(tmp_path, method: str) -> None:
    config = configure("lunar-lander", "smoke", method=method, overrides={"steps_per_epoch": 150})
    assert config.agent.backend == ("sb3" if method == "rararl" else "sbx")  # rararl: SB3 only
    adversarial = get_method(method)
    adversarial.initial_checkpoint(config, tmp_path / "0")
    genomes = [ScenarioSampler("lunar-lander").random(np.random.default_rng(0))]
    request = TrainingRequest(config, 1, genomes, None, lambda e: tmp_path / str(e), tmp_path / "1")
    stats_ = adversarial.train(request)
    assert stats_.adversary_steps == 150 and stats_.total_steps == 150
    adversary = load_agent(config.agent, tmp_path / "1", with_buffer=True, name=ADVERSARY)
    assert adversary.num_timesteps == 150 and adversary.replay_buffer.size() == 150
    expected_shape = (2,)
    assert adversary.action_space.shape == expected_shape


def test_rararl_turns_give_the_adversary_every_xi_plus_first_step() -> None:
    game = AdversaryGame(
        make_env("lunar-lander"), "turns", 0.0, np.random.default_rng(0), turn_interval=3
    )
    agent, adversary = np.zeros(2), np.ones(2)
    took = [np.array_equal(game.executed_action(agent, adversary), adversary) for _ in range(12)]
    assert took == [False, False, False, True] * 3  # ξ protagonist steps, then one adversary


def test_rararl_adversary_turn_spans_its_step_and_the_protagonists() -> None:
    env = make_env("lunar-lander", max_episode_steps=1000)
    game = AdversaryGame(env, "turns", 0.0, np.random.default_rng(0), turn_interval=4)
    calls = []

    def protagonist(obs):
        calls.append(1)
        return np.zeros((len(obs), 2), np.float32)

    as_adversary = AsAdversary(env, game, protagonist)
    as_adversary.reset(seed=2)
    _, reward, *_ = as_adversary.step(np.zeros(2, np.float32))
    reference = make_env("lunar-lander")
    reference.reset(seed=2)
    expected = sum(reference.step(np.zeros(2))[1] for _ in range(5))
    assert len(calls) == 4 and env._t == 5
    assert reward == pytest.approx(-expected)


def test_risk_sensitive_exploration_prefers_low_or_high_variance() -> None:
    import torch
    from stable_baselines3.common.vec_env import DummyVecEnv

    from gc_lib.baselines.risk import RiskSAC

    model = RiskSAC(
        "MlpPolicy",
        DummyVecEnv([lambda: make_env("lunar-lander")]),
        policy_kwargs={"net_arch": [8], "n_critics": 4},
        device="cpu",
    )
    obs = torch.zeros((1, 8))
    actions = torch.stack([torch.zeros((1, 2)), torch.ones((1, 2))])  # 2 candidates

    def fake_critic(o, a):  # same mean 1.0; candidate 1 has spread-out critics
        spread = a[:, :1]
        return tuple(1.0 + spread * d for d in (-1.0, 1.0, -1.0, 1.0))

    model.critic = fake_critic
    model.configure_risk(-1.0, 0.1)
    assert int(model.risk_scores(obs, actions).argmax(0)) == 0  # risk-averse: low variance
    model.configure_risk(+1.0, 0.1)
    assert int(model.risk_scores(obs, actions).argmax(0)) == 1  # risk-seeking: high variance
