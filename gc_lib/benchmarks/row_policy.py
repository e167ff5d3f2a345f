"""Batch policies that compute each row from that row alone, as the benchmarks' hand-written
controllers do: marked with `row_by_row`, they are called on the rows as given, not on the
fixed-shape blocks a network is called on (`gc_lib.rl.policies.act`)."""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

import numpy as np

RowPolicy = TypeVar("RowPolicy", bound=Callable[[np.ndarray], np.ndarray])

_MARK = "row_by_row"


def row_by_row(policy: RowPolicy) -> RowPolicy:
    """Mark ``policy`` as computing each row's action from that row alone (a hand-written
    controller in plain Python or NumPy, not a network, whose actions can depend on the batch's
    shape); returns ``policy`` itself.

    Args:
        policy: the batch policy to mark.
    """
    setattr(policy, _MARK, True)
    return policy


def is_row_by_row(policy: object) -> bool:
    """Whether ``policy`` was marked with `row_by_row`.

    Args:
        policy: a batch policy.
    """
    return bool(getattr(policy, _MARK, False))
