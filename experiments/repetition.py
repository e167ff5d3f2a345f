"""Whether a run repeats a kept record: the same config, and every epoch the two share giving
the same outcomes to the last digit (the training's episodes, failures and rewards, the GA's
statistics, the test and validation evaluations; timings aside), and the same final test
where both have one. A run restarted from scratch on the CPU model and library versions that
made the record repeats it; on another CPU model it is a new training of the same config, and
this says where it first departs."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from schemas.results import RunManifest


def _outcomes(value: Any, path: str = "") -> dict[str, Any]:
    """``value`` (a model dump) flattened to dotted paths, timings (``*seconds``) left out."""
    if isinstance(value, dict):
        flat: dict[str, Any] = {}
        for key, item in value.items():
            if not key.endswith("seconds"):
                flat.update(_outcomes(item, f"{path}.{key}" if path else key))
        return flat
    return {path: value}


ADDED_LATER = frozenset({"ga.curriculum_lineages", "final_epoch"})
"""Figures records made before them hold as None (an epoch's curriculum lineages, the epoch a
final test scored): compared only where both have one."""


def _first_difference(mine: Any, theirs: Any) -> tuple[str, Any, Any] | None:
    """The first dotted path (in ``mine``'s order) whose value differs, with both values (a
    figure of `ADDED_LATER` that one of them lacks is not compared)."""
    a, b = _outcomes(mine), _outcomes(theirs)
    for key in [*a, *[k for k in b if k not in a]]:
        if key in ADDED_LATER and None in (a.get(key), b.get(key)):
            continue
        if a.get(key) != b.get(key):
            return key, a.get(key), b.get(key)
    return None


@dataclass(frozen=True)
class Repetition:
    """How far a run repeats a record: the epochs compared (both have them), the first
    difference (``"epoch 3: evaluation.failure_rate 0.406, record 0.898"``; None: none), and
    whether the final tests were compared (both have one)."""

    epochs_compared: int
    first_difference: str | None
    final_test_compared: bool

    @property
    def repeats(self) -> bool:
        return self.first_difference is None


def repetition(record: RunManifest, run: RunManifest) -> Repetition:
    """Compare ``run`` with ``record``: the config first, then epoch by epoch, then the final
    test; the first difference found ends the comparison."""
    shared = min(len(record.epochs), len(run.epochs))
    final = record.final_test is not None and run.final_test is not None
    # (what is compared, run's, record's, epochs compared once it departs there, final compared)
    stages: list[tuple[str, Any, Any, int, bool]] = [
        ("config", run.config, record.config, 0, False)
    ]
    stages += [
        (f"epoch {mine.epoch}", mine, theirs, mine.epoch, False)
        for mine, theirs in zip(run.epochs[:shared], record.epochs[:shared], strict=True)
    ]
    if final:
        stages.append(("final test", run.final_test, record.final_test, shared, True))
    for where, mine, theirs, epochs, final_compared in stages:
        found = _first_difference(mine.model_dump(), theirs.model_dump())
        if found is not None:
            key, a, b = found
            return Repetition(epochs, f"{where}: {key} {a!r}, record {b!r}", final_compared)
    return Repetition(shared, None, final)


def repetition_text(name: str, result: Repetition) -> str:
    """One line saying whether run ``name`` repeats its record, and how far it was compared."""
    if result.repeats and result.epochs_compared == 0:
        return f"{name}: the record's config; no epoch in both yet"
    if result.repeats:
        final = ", and its final test" if result.final_test_compared else ""
        n = result.epochs_compared
        epochs = "epoch 1" if n == 1 else f"epochs 1-{n}"
        return f"{name}: repeats the record ({epochs}{final})"
    return f"{name}: departs from the record at {result.first_difference}"
