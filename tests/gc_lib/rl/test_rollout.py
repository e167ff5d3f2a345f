"""Batched rollouts equal one-at-a-time replays, in genome order, with one policy call a step."""

from __future__ import annotations

import numpy as np
import pytest

from gc_lib.rl.replay import replay_genome
from gc_lib.rl.rollout import RolloutPool, padded_batch
from gc_lib.rl.scenarios import ScenarioSampler


def test_pool_results_equal_sequential_replays(lander_heuristic) -> None:
    sampler = ScenarioSampler("lunar-lander")
    rng = np.random.default_rng(4)
    genomes = [sampler.random(rng) for _ in range(7)]
    pool = RolloutPool("lunar-lander", n_envs=3)
    results = pool.run(genomes, lander_heuristic)
    assert [r.genome for r in results] == genomes
    for result, genome in zip(results, genomes, strict=True):
        single = replay_genome(genome, lander_heuristic)
        assert (result.reward, result.length, result.outcome) == (
            single.reward,
            single.length,
            single.outcome,
        )
        assert result.failed == (single.outcome != "landed")
    assert pool.env_steps == sum(r.length for r in results)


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
    assert calls[0] == 10
    assert len(calls) == max(r.length for r in results)
    # as episodes end the batch shrinks, padded to a power of two (one compile per shape)
    assert set(calls) <= {1, 2, 4, 8, 10} and sum(calls) >= pool.env_steps
    assert all(r.outcome == "crashed" for r in results)


def test_batches_are_padded_to_powers_of_two_at_most_the_pool() -> None:
    rows = np.arange(15, dtype=np.float32).reshape(5, 3)
    padded = padded_batch(rows, limit=100)
    assert padded.shape == (8, 3)
    assert np.array_equal(padded[:5], rows) and np.array_equal(
        padded[5:], np.repeat(rows[:1], 3, 0)
    )
    assert padded_batch(rows, limit=6).shape == (6, 3)  # never above the pool
    assert padded_batch(rows[:4], limit=100) is not None and len(padded_batch(rows[:4], 100)) == 4
    assert len(padded_batch(rows[:1], limit=100)) == 1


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
    assert pool.closed and calls == [2, 2, 2]
    pool.close()  # idempotent
