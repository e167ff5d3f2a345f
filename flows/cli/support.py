"""What every ``gcurriculum`` command shares: one-line errors (exit 2), the shared validators
(``--set`` parsing, a choice among known values), and Ctrl-C / SIGTERM handling (exit 130 /
143 with how to continue)."""

from __future__ import annotations

import json
import signal
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import typer

from flows.console import err


class UsageError(Exception):
    """Bad user input: reported on one line, exit code 2."""


def fail(message: str) -> typer.Exit:
    err.print(f"[bold red]error:[/] {message}", highlight=False, soft_wrap=True)
    return typer.Exit(code=2)


def check_choice(name: str, value: str, choices: tuple[str, ...] | list[str]) -> None:
    """``value`` is one of ``choices``, else a `UsageError` naming the option."""
    if value not in choices:
        raise UsageError(f"{name}: unknown {name} {value!r} (known: {', '.join(choices)})")


def parse_overrides(pairs: list[str]) -> dict[str, Any]:
    overrides: dict[str, Any] = {}
    for pair in pairs:
        key, sep, raw = pair.partition("=")
        if not sep or not key:
            raise UsageError(f"--set expects KEY=VALUE, got {pair!r}")
        try:
            overrides[key.strip()] = json.loads(raw)
        except json.JSONDecodeError:
            overrides[key.strip()] = raw
    return overrides


class Terminated(Exception):
    """SIGTERM arrived (``docker stop``, a scheduler, ``kill``)."""


def _raise_terminated(signum: int, frame: object) -> None:
    raise Terminated


@contextmanager
def interruptible(kept: str, again: str, progress: str | None = None) -> Iterator[None]:
    """Ctrl-C (exit 130) or SIGTERM (exit 143): say what is kept, how to continue and (with
    ``progress``, a ``gcurriculum`` command line) how to see how far it got.

    Prefect's flow engine handles SIGTERM itself (the flow marks its MLflow run KILLED), then
    re-sends it to the handler it found, this one.
    """
    from prefect.exceptions import TerminationSignal

    previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    except (KeyboardInterrupt, TerminationSignal, Terminated) as error:
        code = 130 if isinstance(error, KeyboardInterrupt) else 143
        what = "interrupted" if code == 130 else "terminated"
        message = f"{what}: {kept}; continue with `gcurriculum {again}`"
        if progress is not None:
            message += f"; how far it got: `gcurriculum {progress}`"
        err.print(message, highlight=False, soft_wrap=True)
        raise typer.Exit(code=code) from None
    finally:
        signal.signal(signal.SIGTERM, previous)
