"""The command line as a user runs it: ``python -m gcurriculum`` in a subprocess, for the tests
that check exit codes, printed output and what a command leaves on disk."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path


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
