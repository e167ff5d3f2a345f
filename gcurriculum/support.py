"""What every ``gcurriculum`` command shares: one-line errors (exit 2), the shared validators
(``--set`` parsing, a choice among known values), and Ctrl-C / SIGTERM handling (exit 130 /
143 with how to continue)."""

from __future__ import annotations

import json
import os
import signal
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import typer
from rich.markup import escape

from flows.console import err


class UsageError(Exception):
    """Bad user input: reported on one line, exit code 2."""


def fail(message: str) -> typer.Exit:
    """Print ``message`` as the one error line (exit code 2). The message is printed as text:
    what a user typed, e.g. a pattern ``^[a-z0-9][a-z0-9._+-]*$`` or a name ``[b]smoke[/b]``,
    is never read as Rich markup."""
    err.print(f"[bold red]error:[/] {escape(message)}", highlight=False, soft_wrap=True)
    return typer.Exit(code=2)


def check_choice(name: str, value: str, choices: tuple[str, ...] | list[str]) -> None:
    """``value`` is one of ``choices``, else a `UsageError` naming the option."""
    if value not in choices:
        raise UsageError(f"{name}: unknown {name} {value!r} (known: {', '.join(choices)})")


def _nearest_existing(path: Path) -> Path:
    for parent in [path, *path.parents]:
        if parent.exists():
            return parent
    return Path(".")


def check_output_dir(name: str, path: Path) -> None:
    """``path`` can be (or already is) a directory this process writes into: a `UsageError`
    naming the option, before any work, if it or a folder above it is a file, or the nearest
    existing folder is not writable."""
    existing = _nearest_existing(path)
    if not existing.is_dir():
        what = "is a file" if existing == path else f"lies under the file {existing}"
        raise UsageError(f"{name}: {path} {what}, not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise UsageError(f"{name}: {existing} is not writable")


def check_output_file(name: str, path: Path) -> None:
    """``path`` can be written as a file: a `UsageError` naming the option, before any work,
    if it is a folder, its folder does not exist (or is a file), or cannot be written."""
    if path.is_dir():
        raise UsageError(f"{name}: {path} is a folder; give a file name")
    folder = path.parent
    if not folder.is_dir():
        missing = "is a file" if folder.exists() else "does not exist"
        raise UsageError(f"{name}: the folder {folder} {missing}")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise UsageError(f"{name}: {folder} is not writable")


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
def unreachable_servers_end_in_one_line(kept: str, again: str) -> Iterator[None]:
    """A run that fails because MLflow or the Prefect server stayed away longer than their
    clients retry (docs/faults.md) ends in one line (exit 1): what failed, what is kept, how to
    continue; not in a traceback."""
    import httpx
    import requests
    from mlflow.exceptions import MlflowException

    try:
        yield
    except (MlflowException, httpx.HTTPError, requests.exceptions.ConnectionError) as error:
        server = (
            "mlflow"
            if isinstance(error, MlflowException | requests.RequestException)
            else "prefect"
        )
        first = (str(error).strip().splitlines() or [type(error).__name__])[0][:300]
        err.print(
            f"[bold red]error:[/] {server}: {escape(first)}; {escape(kept)}; continue with "
            f"`gcurriculum {escape(again)}`",
            highlight=False,
            soft_wrap=True,
        )
        raise typer.Exit(code=1) from None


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
