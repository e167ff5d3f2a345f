"""Result records: the validation-selected epoch, and non-finite values refused."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from schemas.results import select_epoch
from tests.records import evaluation as _evaluation
from tests.records import record as _record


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
