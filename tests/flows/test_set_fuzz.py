"""Property: a malformed ``--set FIELD=VALUE`` for any field of the run config is one line
naming the field, exit code 2, and nothing written.

Every leaf field of `RunConfig` (walked from the schema, so a new field is covered the day it
is added) gets malformed values drawn at random (a fixed seed: the same draws each run) from
pools that no field of its type accepts: booleans and text for numbers, tables and lists of
tables for anything, numbers and lists for text and choices. The commands run in this process
(typer's runner, the app the console script calls)."""

from __future__ import annotations

import json
import types
import typing
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from pydantic import BaseModel
from typer.testing import CliRunner

from gcurriculum import app
from schemas.config import RunConfig

ANYTHING = [{"?": 1}, [{"?": 1}], {"nested": {"deeper": [1, 2]}}]
"""Refused by every field: no field takes a table with an unknown key or a list of tables."""
NUMBER = [True, False, "12", "0.5", "many", [3], None]
TEXT = [12345, 0.5, [1, 2], True]
FLAG = ["maybe", [1], 7.5]
LIST = ["abc", 3, [True], [-1], ["x"]]


def _leaves(model: type[BaseModel], prefix: str = "") -> list[tuple[str, Any]]:
    """(dotted name, annotation) of every field that is not itself a section."""
    out = []
    for name, field in model.model_fields.items():
        dotted = f"{prefix}{name}"
        annotation = field.annotation
        section = _section(annotation)
        if section is not None and name != "failure":
            out += _leaves(section, f"{dotted}.")
        else:
            out.append((dotted, annotation))
    return out


def _section(annotation: Any) -> type[BaseModel] | None:
    return (
        annotation if isinstance(annotation, type) and issubclass(annotation, BaseModel) else None
    )


def _kinds(annotation: Any) -> set[str]:
    """What a field's annotation accepts, coarsely: number, text, flag, list, model, none."""
    origin = typing.get_origin(annotation)
    if origin is typing.Annotated:
        return _kinds(typing.get_args(annotation)[0])
    if origin in (typing.Union, types.UnionType):
        return set().union(*(_kinds(a) for a in typing.get_args(annotation)))
    if origin is typing.Literal:
        return {"text"}
    if origin in (list, tuple):
        return {"list"}
    if annotation is type(None):
        return {"none"}
    if annotation is bool:
        return {"flag"}
    if annotation in (int, float):
        return {"number"}
    if annotation is str:
        return {"text"}
    if _section(annotation) is not None:
        return {"model"}
    raise AssertionError(f"a field type this test does not know: {annotation!r}")


def _pool(kinds: set[str]) -> list[Any]:
    """Values refused by every kind the field accepts."""
    candidates = [*NUMBER, *TEXT, *FLAG, *LIST]
    refused = []
    for value in candidates:
        taken = (
            ("number" in kinds and isinstance(value, int | float) and not isinstance(value, bool))
            or ("text" in kinds and isinstance(value, str))
            or ("flag" in kinds and (isinstance(value, bool) or value in ("maybe",)))
            or ("list" in kinds and isinstance(value, list))
            or ("none" in kinds and value is None)
            or ("model" in kinds and isinstance(value, str))  # a failure rule as text
        )
        if not taken:
            refused.append(value)
    return [*ANYTHING, *refused]


FIELDS = _leaves(RunConfig)
DRAWS = 3
RNG = np.random.default_rng(20261223)
CASES = [
    (name, value)
    for name, annotation in FIELDS
    for value in (
        _pool(_kinds(annotation))[i]
        for i in RNG.choice(len(_pool(_kinds(annotation))), DRAWS, replace=False)
    )
]


def test_every_field_is_covered() -> None:
    names = {name for name, _ in FIELDS}
    assert {"epochs", "agent.buffer_size", "ga.min_iterations", "env.failure"} <= names
    assert len(names) >= 50  # the whole schema, not a sample


@pytest.mark.parametrize(("field", "value"), CASES, ids=[f"{f}={v!r}" for f, v in CASES])
def test_a_malformed_value_is_one_line_naming_the_field(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, field: str, value: Any
) -> None:
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MLFLOW_TRACKING_URI", f"sqlite:///{tmp_path / 'mlflow.db'}")
    monkeypatch.setenv("COLUMNS", "300")
    text = json.dumps(value)
    args = ["train", "--preset", "smoke", "--set", f"{field}={text}", "--run-dir", "run"]
    result = CliRunner().invoke(app, args)
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.exit_code == 2, (field, value, result.output)
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert f"error: {field}" in lines[0] or f"error: {field.rsplit('.', 1)[0]}" in lines[0]
    assert list(tmp_path.iterdir()) == []  # no run directory, no mlflow.db
