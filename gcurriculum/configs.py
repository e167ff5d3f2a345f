"""``show-config`` and ``config-reference``: what a command would train with, and every field."""

from __future__ import annotations

# The commands import what they run inside their bodies (see gcurriculum/__init__.py): --help
# and a refused input answer before torch, JAX, Prefect's engine or MLflow load.
from typing import TYPE_CHECKING, Annotated

import typer

from flows.console import out
from gc_lib.methods.registry import configure
from gcurriculum.support import UsageError, fail, parse_overrides
from schemas.presets import ConfigError

if TYPE_CHECKING:
    pass

app = typer.Typer()


@app.command("show-config")
def show_config(
    benchmark: Annotated[str, typer.Option()] = "lunar-lander",
    preset: Annotated[str, typer.Option()] = "demo",
    method: Annotated[str, typer.Option()] = "gc",
    set_: Annotated[list[str] | None, typer.Option("--set")] = None,
) -> None:
    """Print the full, validated configuration a train command would use."""
    try:
        config = configure(benchmark, preset, method=method, overrides=parse_overrides(set_ or []))
    except (ConfigError, UsageError) as error:
        raise fail(str(error)) from None
    out.print_json(config.model_dump_json())


@app.command("config-reference")
def config_reference_command() -> None:
    """Print the configuration reference (Markdown) generated from the config models."""
    from schemas.reference import config_reference

    print(config_reference())


@app.command("methods")
def list_methods() -> None:
    """The training methods: what each does, where it runs, and whether it can warm-start."""
    from rich.table import Table

    from gc_lib.methods.registry import METHODS

    table = Table("method", "what it does", "runs on", "backends", "warm start")
    for method in METHODS.values():
        table.add_row(
            method.id,
            method.summary,
            "built-in benchmarks" if method.needs else "any gymnasium env",
            "sb3" if method.sb3_only else "sb3, sbx",
            "yes" if method.warm_start else "no",
        )
    out.print(table)
