"""Result records: the validation-selected epoch, and non-finite values refused."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from schemas.results import EpochRecord, EvaluationResult, GAStats, TrainStats, select_epoch


def _evaluation(failure_rate: float, reward: float) -> EvaluationResult:
    return EvaluationResult(
        episodes=100,
        failures=round(100 * failure_rate),
        failure_rate=failure_rate,
        failure_rate_stderr=0.0,
        failure_rate_ci_low=0.0,
        failure_rate_ci_high=1.0,
        mean_reward=reward,
        reward_stderr=0.0,
        mean_episode_length=100.0,
        outcomes={},
        env_steps=10_000,
    )


def _record(epoch: int, validation: tuple[float, float] | None, test: float = 0.5) -> EpochRecord:
    ga = GAStats(
        iterations=0,
        episodes=0,
        env_steps=0,
        failures_found=0,
        curriculum_size=0,
        population_failure_rates=[],
        mean_genome_length=0.0,
        curriculum_genetic_distance=0.0,
        seconds=0.0,
    )
    train = TrainStats(
        steps=1,
        episodes=1,
        failures=0,
        mean_reward=0.0,
        mean_genetic_distance=0.0,
        total_steps=epoch,
        seconds=0.0,
    )
    return EpochRecord(
        epoch=epoch,
        ga=ga,
        train=train,
        evaluation=_evaluation(test, 0.0),
        validation=None if validation is None else _evaluation(*validation),
        eval_seconds=0.0,
        env_steps_total=epoch,
    )


def test_selection_uses_validation_only_then_reward_then_the_later_epoch() -> None:
    records = [
        _record(1, (0.30, 100.0), test=0.01),  # best on the test set: never looked at
        _record(2, (0.10, 150.0), test=0.40),
        _record(3, (0.10, 200.0), test=0.30),  # same validation failures, more reward
        _record(4, (0.20, 250.0), test=0.02),
    ]
    assert select_epoch(records) == 3
    records.append(_record(5, (0.10, 200.0)))  # a tie in both: the later epoch
    assert select_epoch(records) == 5


def test_without_validation_the_last_epoch_is_selected() -> None:
    assert select_epoch([_record(1, None), _record(2, None)]) == 2
    with pytest.raises(ValueError, match="no committed epoch"):
        select_epoch([])


@pytest.mark.parametrize("value", [float("nan"), float("inf"), float("-inf")])
def test_results_refuse_non_finite_numbers(value: float) -> None:
    with pytest.raises(ValidationError, match="mean_reward"):
        _evaluation(0.1, value)
