"""The command line as a user runs it: ``python -m gcurriculum`` in a subprocess (`run_cli`),
for the tests that check what only a real process shows (its exit status, every line it
prints, a console script's ``sys.path``, a kill), or the same app object in this process
(`invoke_cli`, typer's runner), for the tests that check what a command does and says. A
process costs 10-15 s of imports here; the app in this process has them already."""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import traceback
from dataclasses import dataclass
from pathlib import Path

from typer.testing import CliRunner

from flows.cluster import environment
from gcurriculum import app


def prefect_server_env() -> dict[str, str]:
    """``PREFECT_API_URL`` of the Prefect server this test process talks to (the session's
    test server), for a subprocess to use it rather than start an ephemeral server of its own
    (10-25 s a process here); empty outside one."""
    from prefect.settings import PREFECT_API_URL

    url = PREFECT_API_URL.value()
    return {"PREFECT_API_URL": str(url)} if url else {}


def run_cli(
    *args: str, cwd: Path, tracking: Path | None = None, columns: int = 200, timeout: int = 600
) -> subprocess.CompletedProcess[str]:
    """``gcurriculum ARGS`` in ``cwd``, tracking into the SQLite store ``tracking`` (None: the
    command's own default), its output ``columns`` wide, on the test's Prefect server if any."""
    env = {k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"}
    if tracking is not None:
        env["MLFLOW_TRACKING_URI"] = f"sqlite:///{tracking}"
    return subprocess.run(
        [sys.executable, "-m", "gcurriculum", *args],
        cwd=cwd,
        env={**env, **prefect_server_env(), "COLUMNS": str(columns)},
        capture_output=True,
        text=True,
        timeout=timeout,
    )


@dataclass(frozen=True)
class Invocation:
    """What `invoke_cli` saw, named as `subprocess.CompletedProcess` names it."""

    returncode: int
    stdout: str
    stderr: str


def start_cli(*args: str, cwd: Path, env: dict[str, str] | None = None) -> subprocess.Popen[str]:
    """``gcurriculum ARGS`` started in its own process group (to kill it whole or alone), its
    stderr piped as text, its MLflow store ``cwd/mlflow.db``, on the session's Prefect server.

    Args:
        *args: the command line after ``gcurriculum``.
        cwd: where it runs.
        env: more environment variables.
    """
    variables = {**os.environ, "MLFLOW_TRACKING_URI": f"sqlite:///{cwd / 'mlflow.db'}"}
    variables.update(prefect_server_env())
    variables.update(env or {})
    return subprocess.Popen(
        [sys.executable, "-m", "gcurriculum", *args],
        cwd=cwd,
        env=variables,
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        text=True,
        start_new_session=True,
    )


def invoke_cli(
    *args: str,
    cwd: Path,
    tracking: Path | None = None,
    columns: int = 200,
    env: dict[str, str] | None = None,
) -> Invocation:
    """``gcurriculum ARGS`` as `run_cli` runs it (``cwd``, the store ``tracking`` or the
    command's own default, ``columns`` wide, and the variables ``env`` on top), in this
    process. An exception the app lets through ends as it would a process: exit status 1, its
    traceback on stderr."""
    tracking_uri = None if tracking is None else f"sqlite:///{tracking}"
    values = {"MLFLOW_TRACKING_URI": tracking_uri, "COLUMNS": str(columns), **(env or {})}
    with environment(values), contextlib.chdir(cwd):
        result = CliRunner().invoke(app, list(args))
    stderr = result.stderr
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        stderr += "".join(traceback.format_exception(result.exception))
    return Invocation(returncode=result.exit_code, stdout=result.stdout, stderr=stderr)
