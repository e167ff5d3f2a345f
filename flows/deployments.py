"""Prefect deployments served from this machine (no server or work pool needed): training, and
re-training behind the promotion gate, optionally on a schedule. For a Prefect server and a
worker, ``prefect.yaml`` at the root describes the same deployments (``prefect deploy --all``).

``gcurriculum serve --preset demo --cron "0 3 * * *"`` registers a deployment whose default
parameters are the validated config, then serves it: runs triggered from the Prefect UI, the
API or the schedule execute here, each in a new run directory and a new MLflow run (so a
nightly re-train is one more row in the benchmark's experiment). Point ``PREFECT_API_URL`` at a
Prefect server (see docker/) for the UI; ``MLFLOW_TRACKING_URI`` at the shared MLflow server.
"""

from __future__ import annotations

from prefect import serve
from prefect.client.schemas.objects import ConcurrencyLimitConfig, ConcurrencyLimitStrategy
from prefect.client.schemas.schedules import CronSchedule
from prefect.deployments.runner import RunnerDeployment

from flows.genetic_curriculum import genetic_curriculum
from flows.retrain import retrain
from schemas.config import RunConfig
from schemas.promotion import RetrainConfig


def training_deployment(
    config: RunConfig, name: str | None = None, cron: str | None = None, timezone: str = "UTC"
) -> RunnerDeployment:
    """A deployment of `genetic_curriculum` with ``config`` as its default parameter (on the
    schedule ``cron`` in ``timezone``, if given)."""
    return genetic_curriculum.to_deployment(
        name=name or f"{config.benchmark}-{config.method}-{config.preset}",
        parameters={"config": config.model_dump(mode="json")},
        schedule=CronSchedule(cron=cron, timezone=timezone) if cron else None,
        tags=[config.benchmark, config.method, config.preset],
        description=f"Train {config.method} on {config.benchmark} ({config.preset} preset).",
    )


def retrain_deployment(
    request: RetrainConfig, name: str | None = None, cron: str | None = None, timezone: str = "UTC"
) -> RunnerDeployment:
    """A deployment of the `retrain` flow; at most one run at a time (a run scheduled while one
    still goes waits for it)."""
    return retrain.to_deployment(
        name=name or f"retrain-{request.benchmark}-{request.method}",
        parameters={"request": request.model_dump(mode="json")},
        schedule=CronSchedule(cron=cron, timezone=timezone) if cron else None,
        concurrency_limit=ConcurrencyLimitConfig(
            limit=1, collision_strategy=ConcurrencyLimitStrategy.ENQUEUE
        ),
        tags=[request.benchmark, request.method, "retrain"],
        description=f"Re-train {request.method} on {request.benchmark} behind the McNemar gate.",
    )


def serve_deployment(deployment: RunnerDeployment) -> None:
    """Register and serve a deployment until interrupted."""
    serve(deployment)
