"""Names the pipeline gives things in MLflow, and how to read them back: one place for both.

- experiment ``gcurriculum-<benchmark>`` (one per benchmark or gymnasium environment id);
- registered model ``gcurriculum-<benchmark>-<method>`` (one per benchmark and method);

with ``/`` and ``:`` of a gymnasium id (``my_pkg:MyEnv-v0``) written ``-`` (`slug`).
"""

from __future__ import annotations

import re

from schemas.benchmark import BENCHMARK_IDS, ENV_ID_PATTERN, slug

PREFIX = "gcurriculum"


def experiment_name(benchmark: str) -> str:
    return f"{PREFIX}-{slug(benchmark)}"


def registered_model_name(benchmark: str, method: str) -> str:
    return f"{PREFIX}-{slug(benchmark)}-{method}"


def benchmark_of_model(model_uri: str) -> str | None:
    """The benchmark in ``models:/gcurriculum-<benchmark>-<method>/<version or @alias>``, or
    None for a model this pipeline did not name."""
    name = model_uri.removeprefix("models:/").split("/")[0].split("@")[0]
    rest = name.removeprefix(f"{PREFIX}-")
    if rest == name:
        return None
    matches = [b for b in BENCHMARK_IDS if rest.startswith(f"{b}-")]
    if matches:
        return max(matches, key=len)
    env_id = re.match(r"^(.+?-v\d+)-", rest)  # a gymnasium id: Name-vN-<method>
    return env_id.group(1) if env_id and ENV_ID_PATTERN.match(env_id.group(1)) else None


def archive_experiment_name(benchmark: str) -> str:
    """Where the failure archive's versions live: one MLflow run per version."""
    return f"{experiment_name(benchmark)}-failure-archive"


def artifact_key(text: str) -> str:
    """A Prefect artifact key for ``text``: lowercase letters, digits and dashes only."""
    return re.sub(r"[^a-z0-9-]+", "-", text.lower()).strip("-")
