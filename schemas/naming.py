"""Names the pipeline gives things in MLflow, and how to read them back: one place for both.

- experiment ``gcurriculum-<benchmark>`` (one per benchmark);
- registered model ``gcurriculum-<benchmark>-<method>`` (one per benchmark and method).
"""

from __future__ import annotations

from schemas.benchmark import BENCHMARK_IDS

PREFIX = "gcurriculum"


def experiment_name(benchmark: str) -> str:
    return f"{PREFIX}-{benchmark}"


def registered_model_name(benchmark: str, method: str) -> str:
    return f"{PREFIX}-{benchmark}-{method}"


def benchmark_of_model(model_uri: str) -> str | None:
    """The benchmark in ``models:/gcurriculum-<benchmark>-<method>/<version or @alias>``, or
    None for a model this pipeline did not name."""
    name = model_uri.removeprefix("models:/").split("/")[0].split("@")[0]
    rest = name.removeprefix(f"{PREFIX}-")
    if rest == name:
        return None
    matches = [b for b in BENCHMARK_IDS if rest.startswith(f"{b}-")]
    return max(matches, key=len) if matches else None


def archive_experiment_name(benchmark: str) -> str:
    """Where the failure archive's versions live: one MLflow run per version."""
    return f"{experiment_name(benchmark)}-failure-archive"
