"""``serve``: a Prefect deployment of training or re-training, on demand or on a schedule."""

from __future__ import annotations

# The commands import what they run inside their bodies (see gcurriculum/__init__.py): --help
# and a refused input answer before torch, JAX, Prefect's engine or MLflow load.
from typing import TYPE_CHECKING, Annotated

import typer
from pydantic import ValidationError

from gc_lib.methods.registry import configure
from gcurriculum.support import UsageError, fail, parse_overrides
from schemas.presets import ConfigError, format_validation_error

if TYPE_CHECKING:
    pass

app = typer.Typer()


@app.command()
def serve(
    benchmark: Annotated[str, typer.Option()] = "lunar-lander",
    method: Annotated[str, typer.Option()] = "gc",
    preset: Annotated[str, typer.Option()] = "demo",
    seed: Annotated[int, typer.Option()] = 0,
    set_: Annotated[list[str] | None, typer.Option("--set")] = None,
    name: Annotated[str | None, typer.Option(help="Deployment name.")] = None,
    cron: Annotated[str | None, typer.Option(help='Schedule, e.g. "0 3 * * *".')] = None,
    timezone: Annotated[str, typer.Option(help="Time zone of the schedule.")] = "UTC",
    retrain: Annotated[
        bool,
        typer.Option(
            "--retrain",
            help="Serve the retrain flow (champion/challenger gate, one run at a time) instead "
            "of plain training.",
        ),
    ] = False,
    epochs: Annotated[int, typer.Option(help="--retrain: epochs per re-training.")] = 2,
) -> None:
    """Serve a Prefect deployment from this machine (runs on demand or on a schedule)."""
    try:
        overrides = parse_overrides(set_ or [])
        config = configure(benchmark, preset, method=method, seed=seed, overrides=overrides)
        _check_timezone(timezone)  # also without --cron: a typo is a typo
        if cron is not None:
            from prefect.client.schemas.schedules import CronSchedule

            CronSchedule(cron=cron, timezone=timezone)
        if retrain:
            from schemas.promotion import RetrainConfig

            request = RetrainConfig(
                benchmark=config.benchmark,
                method=config.method,
                preset=preset,
                epochs=epochs,
                overrides=overrides,
            )
    except (ConfigError, UsageError) as error:
        raise fail(str(error)) from None
    except ValidationError as error:
        raise fail(format_validation_error(error)) from None
    from flows.deployments import retrain_deployment, serve_deployment, training_deployment

    if retrain:
        serve_deployment(retrain_deployment(request, name, cron, timezone))
    else:
        serve_deployment(training_deployment(config, name, cron, timezone))


def _check_timezone(timezone: str) -> None:
    """An IANA time zone name, else a `UsageError` naming the option."""
    import zoneinfo

    try:
        zoneinfo.ZoneInfo(timezone)
    except (zoneinfo.ZoneInfoNotFoundError, ValueError):
        raise UsageError(
            f"timezone: unknown time zone {timezone!r} (an IANA name, e.g. UTC or Europe/Berlin)"
        ) from None
