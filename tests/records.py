"""Result records for tests that need committed epochs without training them."""

from __future__ import annotations

from gc_lib.ga.stats import search_stats
from schemas.results import EpochRecord, EvaluationResult, TrainStats


def evaluation(
    failure_rate: float = 0.5, reward: float = 0.0, episodes: int = 100
) -> EvaluationResult:
    failures = round(episodes * failure_rate)
    return EvaluationResult(
        episodes=episodes,
        failures=failures,
        failure_rate=failures / episodes,
        failure_rate_stderr=0.0,
        failure_rate_ci_low=0.0,
        failure_rate_ci_high=1.0,
        mean_reward=reward,
        reward_stderr=0.0,
        mean_episode_length=100.0,
        outcomes={"crashed": failures, "landed": episodes - failures},
        env_steps=100 * episodes,
    )


def record(
    epoch: int,
    validation: tuple[float, float] | None = None,
    test: float = 0.5,
    train_failures: int = 1,
) -> EpochRecord:
    """Epoch ``epoch``: test failure rate ``test``; ``validation`` = (failure rate, reward)."""
    train = TrainStats(
        steps=10,
        episodes=1,
        failures=train_failures,
        mean_reward=-1.0,
        mean_genetic_distance=0.0,
        total_steps=10 * epoch,
        seconds=0.1,
    )
    return EpochRecord(
        epoch=epoch,
        ga=search_stats(),
        train=train,
        evaluation=evaluation(test),
        validation=None if validation is None else evaluation(*validation),
        eval_seconds=0.1,
        env_steps_total=epoch,
    )
