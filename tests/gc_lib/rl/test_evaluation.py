"""Evaluation statistics: exact failure rate, standard errors and Wilson interval."""

from __future__ import annotations

import math

import pytest
from scipy.stats import binomtest

from gc_lib.rl.evaluation import summarize
from gc_lib.rl.rollout import EpisodeResult
from schemas import Genome


def _result(failed: bool, reward: float, outcome: str, length: int = 10) -> EpisodeResult:
    genome = Genome(benchmark="lunar-lander", seed=0)
    return EpisodeResult(genome, failed, outcome, reward, length, genes_used=0, realised=genome)


def test_summary_values_are_exact() -> None:
    results = [
        _result(True, 1.0, "crashed", 5),
        _result(False, 2.0, "landed", 10),
        _result(False, 3.0, "landed", 15),
        _result(True, 4.0, "timeout", 20),
    ]
    summary = summarize(results)
    assert (summary.episodes, summary.failures, summary.failure_rate) == (4, 2, 0.5)
    assert summary.failure_rate_stderr == pytest.approx(0.25)
    assert summary.mean_reward == 2.5
    assert summary.reward_stderr == pytest.approx(math.sqrt(5 / 3) / 2)
    interval = binomtest(2, 4).proportion_ci(method="wilson")
    assert (summary.failure_rate_ci_low, summary.failure_rate_ci_high) == pytest.approx(
        (interval.low, interval.high)
    )
    assert summary.outcomes == {"crashed": 1, "landed": 2, "timeout": 1}
    assert (summary.mean_episode_length, summary.env_steps) == (12.5, 50)


def test_summary_of_nothing_is_an_error() -> None:
    with pytest.raises(ValueError, match="zero episodes"):
        summarize([])
