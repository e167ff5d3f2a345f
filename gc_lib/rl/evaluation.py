"""Evaluation: policies played on scenario sets (`play`, `evaluate`), and the statistics of
the episodes (`summarize`: failure rate and mean reward with standard errors)."""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.stats import binomtest

from gc_lib.rl.policies import Policy
from gc_lib.rl.rollout import EpisodeResult, RolloutPool
from schemas import Genome
from schemas.results import EvaluationResult


def summarize(results: Sequence[EpisodeResult]) -> EvaluationResult:
    """Failure rate (binomial standard error and Wilson 95% interval) and reward (mean, s.e.).

    Args:
        results: the episodes (not empty: ValueError).
    """
    n = len(results)
    if n == 0:
        raise ValueError("cannot summarise zero episodes")
    failures = sum(r.failed for r in results)
    p = failures / n
    rewards = np.array([r.reward for r in results], dtype=np.float64)
    interval = binomtest(failures, n).proportion_ci(confidence_level=0.95, method="wilson")
    return EvaluationResult(
        episodes=n,
        failures=failures,
        failure_rate=p,
        failure_rate_stderr=float(np.sqrt(p * (1.0 - p) / n)),
        failure_rate_ci_low=float(interval.low),
        failure_rate_ci_high=float(interval.high),
        mean_reward=float(rewards.mean()),
        reward_stderr=float(rewards.std(ddof=1) / np.sqrt(n)) if n > 1 else 0.0,
        mean_episode_length=float(np.mean([r.length for r in results])),
        outcomes=dict(sorted(Counter(r.outcome for r in results).items())),
        env_steps=int(sum(r.length for r in results)),
    )


def play(
    benchmark: str,
    jobs: Sequence[tuple[Policy, Sequence[Genome]]],
    env_options: dict[str, Any] | None = None,
    envs: int = 100,
) -> list[list[EpisodeResult]]:
    """Each ``(policy, scenarios)`` job played on one `RolloutPool` of at most ``envs``
    environments, made with ``env_options`` (`gc_lib.benchmarks.options.env_kwargs`): the one
    way the stages, the promotion gate and the CLI roll policies out on scenario sets.

    Args:
        benchmark: the benchmark played (a built-in one or a gymnasium id).
        jobs: ``(policy, scenarios)`` pairs, played in order; one list of results each, in the order
            of its scenarios.
        env_options: the environments' keyword arguments (None: the benchmark's defaults).
        envs: the most environments the pool runs at once.
    """
    largest = max((len(scenarios) for _, scenarios in jobs), default=0)
    if largest == 0:
        return [[] for _ in jobs]
    with RolloutPool(benchmark, min(envs, largest), **(env_options or {})) as pool:
        return [pool.run(scenarios, policy) if scenarios else [] for policy, scenarios in jobs]


def evaluate(
    benchmark: str,
    policy: Policy,
    scenarios: Sequence[Genome],
    env_options: dict[str, Any] | None = None,
    envs: int = 100,
) -> EvaluationResult:
    """`summarize` of ``policy`` on ``scenarios``.

    Args:
        benchmark: the benchmark played (a built-in one or a gymnasium id).
        policy: the policy played.
        scenarios: the scenarios, one episode each.
        env_options: the environments' keyword arguments (None: the benchmark's defaults).
        envs: the most environments run at once.
    """
    return summarize(play(benchmark, [(policy, scenarios)], env_options, envs)[0])
