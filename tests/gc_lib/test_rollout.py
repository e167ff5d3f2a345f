"""Batched rollouts equal one-at-a-time replays, in genome order, with one policy call a step."""

from __future__ import annotations

import numpy as np
import pytest

from gc_lib.replay import replay_genome
from gc_lib.rollout import RolloutPool
from gc_lib.scenarios import ScenarioSampler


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
    assert sum(calls) == pool.env_steps
    assert all(r.outcome == "crashed" for r in results)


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
