"""What a run's environments are built with: `env_kwargs` of a config, and its JSON record.

Every environment of a run (training, the GA's population, evaluation, replay, the registered
model's client) is made with the same keyword arguments: the episode budget, and for a
gymnasium environment its failure predicate and scenario steps. The record travels with a
registered model (its ``model_config`` and a version tag) so that whoever loads it plays the
run's episodes.
"""

from __future__ import annotations

from typing import Any

from schemas.benchmark import is_builtin
from schemas.config import FailureSpec, RunConfig


def env_kwargs(config: RunConfig) -> dict[str, Any]:
    """Keyword arguments every benchmark environment of this run is built with.

    Args:
        config: the run's configuration.
    """
    kwargs: dict[str, Any] = {}
    if config.max_episode_steps is not None:
        kwargs["max_episode_steps"] = config.max_episode_steps
    if not is_builtin(config.benchmark):
        kwargs["failure"] = config.env.failure
        kwargs["scenario_steps"] = config.env.scenario_steps
    return kwargs


def env_record(config: RunConfig) -> dict[str, Any]:
    """`env_kwargs` as JSON-ready data (the failure predicate as a dict).

    Args:
        config: the run's configuration.
    """
    record = dict(env_kwargs(config))
    if "failure" in record:
        failure = record["failure"]
        record["failure"] = None if failure is None else failure.model_dump(mode="json")
        record["scenario_steps"] = list(record["scenario_steps"])
    return record


def env_kwargs_of_record(record: dict[str, Any] | None) -> dict[str, Any]:
    """The inverse of `env_record` (None or empty: the benchmark's defaults).

    Args:
        record: an `env_record` as stored (None: the benchmark's defaults).
    """
    kwargs = dict(record or {})
    if "failure" in kwargs:
        failure = kwargs["failure"]
        kwargs["failure"] = None if failure is None else FailureSpec.model_validate(failure)
        kwargs["scenario_steps"] = tuple(kwargs.get("scenario_steps", ()))
    return kwargs
