"""Batched rollouts equal one-at-a-time replays, in genome order, with one policy call a step."""

from __future__ import annotations

import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv

from gc_lib.benchmarks import make_env
from gc_lib.benchmarks.lunar_lander import heuristic_actions
from gc_lib.benchmarks.row_policy import is_row_by_row, row_by_row
from gc_lib.rl.agents import make_agent
from gc_lib.rl.policies import POLICY_ROWS, SB3Policy, act
from gc_lib.rl.replay import replay_genome
from gc_lib.rl.rollout import RolloutPool
from gc_lib.rl.scenarios import ScenarioSampler
from schemas.presets import build_config
from tests.agent_state import BACKENDS


def _same_as_replays(results, genomes, policy) -> None:
    """Each pool result is its genome's one-environment replay, to the last bit of the return."""
    for result, genome in zip(results, genomes, strict=True):
        single = replay_genome(genome, policy)
        assert (result.reward, result.length, result.outcome) == (
            single.reward,
            single.length,
            single.outcome,
        )


def test_pool_results_equal_sequential_replays(lander_heuristic) -> None:
    sampler = ScenarioSampler("lunar-lander")
    rng = np.random.default_rng(4)
    genomes = [sampler.random(rng) for _ in range(7)]
    pool = RolloutPool("lunar-lander", n_envs=3)
    results = pool.run(genomes, lander_heuristic)
    assert [r.genome for r in results] == genomes
    _same_as_replays(results, genomes, lander_heuristic)
    assert [r.failed for r in results] == [r.outcome != "landed" for r in results]
    assert pool.env_steps == sum(r.length for r in results)


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_network_plays_each_scenario_in_a_pool_as_in_a_replay(backend: str) -> None:
    """A trained-size network (the paper preset's, fresh) in a pool of 7 environments, where
    each episode meets batches of every size as the others end, and in one-environment replays:
    the same episodes to the last bit of the return."""
    config = build_config("lunar-lander", "paper", overrides={"agent.backend": backend})
    model = make_agent(config.agent, DummyVecEnv([lambda: make_env("lunar-lander")]), seed=3)
    policy = SB3Policy(model)
    genomes = [ScenarioSampler("lunar-lander").random(np.random.default_rng(s)) for s in range(20)]
    with RolloutPool("lunar-lander", n_envs=7) as pool:
        results = pool.run(genomes, policy)
    _same_as_replays(results, genomes, policy)


def test_policy_is_called_once_per_step_on_the_batch(engines_off) -> None:
    calls: list[int] = []

    def counting(observations: np.ndarray) -> np.ndarray:
        calls.append(len(observations))
        return engines_off(observations)

    sampler = ScenarioSampler("lunar-lander")
    rng = np.random.default_rng(0)
    genomes = [sampler.random(rng) for _ in range(10)]
    pool = RolloutPool("lunar-lander", n_envs=10)
    results = pool.run(genomes, counting)
    assert len(calls) == max(r.length for r in results)
    # as episodes end the batch shrinks; the policy always sees one shape (one compile)
    assert set(calls) == {POLICY_ROWS}
    assert all(r.outcome == "crashed" for r in results)


def test_act_calls_the_policy_on_full_blocks_and_returns_a_row_per_observation() -> None:
    seen: list[np.ndarray] = []

    def doubling(observations: np.ndarray) -> np.ndarray:
        seen.append(observations.copy())
        return observations * 2

    rows = np.arange(3 * (POLICY_ROWS + 5), dtype=np.float32).reshape(-1, 3)
    np.testing.assert_array_equal(act(doubling, rows), rows * 2)
    assert [len(block) for block in seen] == [POLICY_ROWS, POLICY_ROWS]
    np.testing.assert_array_equal(seen[1][:5], rows[POLICY_ROWS:])
    np.testing.assert_array_equal(
        seen[1][5:], np.repeat(rows[POLICY_ROWS:][:1], POLICY_ROWS - 5, 0)
    )
    np.testing.assert_array_equal(act(doubling, rows[:1]), rows[:1] * 2)
    with pytest.raises(ValueError, match="no observations"):
        act(doubling, rows[:0])


def test_a_row_by_row_policy_is_called_on_the_rows_as_given_and_plays_the_same() -> None:
    """The hand-written lander (marked `row_by_row`) sees each step's active rows, unpadded,
    and every episode ends as it does when called on padded blocks like a network."""
    calls: list[int] = []

    @row_by_row
    def counting(observations: np.ndarray) -> np.ndarray:
        calls.append(len(observations))
        return heuristic_actions(observations)

    def padded(observations: np.ndarray) -> np.ndarray:
        return heuristic_actions(observations)

    assert is_row_by_row(heuristic_actions) and not is_row_by_row(padded)
    genomes = [ScenarioSampler("lunar-lander").genome(seed) for seed in range(12)]
    with RolloutPool("lunar-lander", n_envs=5, max_episode_steps=150) as pool:
        unpadded, blocks = pool.run(genomes, counting), pool.run(genomes, padded)
    assert calls[0] == 5 and calls[-1] < 5 and max(calls) == 5
    assert sum(calls) == sum(r.length for r in unpadded)
    assert unpadded == blocks


@pytest.mark.parametrize("backend", BACKENDS)
def test_an_observations_action_does_not_depend_on_its_batch(backend: str) -> None:
    """The paper preset's [400, 300] network (where SBX's actions differed in their last bits
    between batches of 1-64 rows and of 128): through `act`, bit for bit the same action for an
    observation alone, among others, or in another order."""
    config = build_config("lunar-lander", "paper", overrides={"agent.backend": backend})
    model = make_agent(config.agent, DummyVecEnv([lambda: make_env("lunar-lander")]), seed=0)
    policy = SB3Policy(model)
    rng = np.random.default_rng(0)
    obs = rng.uniform(-1, 1, size=(POLICY_ROWS + 30, 8)).astype(np.float32)
    together = act(policy, obs)
    for n in (1, 2, 3, 7, 16, 33, 64, 100):
        np.testing.assert_array_equal(act(policy, obs[:n]), together[:n])
    order = rng.permutation(len(obs))
    np.testing.assert_array_equal(act(policy, obs[order]), together[order])
    np.testing.assert_array_equal(act(policy, obs[POLICY_ROWS - 3 :]), together[POLICY_ROWS - 3 :])


def test_a_pool_is_closed_when_a_rollout_raises(engines_off) -> None:
    calls = []

    def breaks_on_step_3(observations: np.ndarray) -> np.ndarray:
        calls.append(len(observations))
        if len(calls) == 3:
            raise RuntimeError("policy failed")
        return engines_off(observations)

    genomes = [ScenarioSampler("lunar-lander").genome(seed) for seed in range(4)]
    pool = RolloutPool("lunar-lander", n_envs=2)
    with pytest.raises(RuntimeError, match="policy failed"), pool:
        pool.run(genomes, breaks_on_step_3)
    assert pool.closed and calls == [POLICY_ROWS] * 3
    pool.close()  # idempotent
