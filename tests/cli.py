"""The command line as a user runs it: ``python -m flows.cli`` in a subprocess, for the tests
that check exit codes, printed output and what a command leaves on disk."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path


def run_cli(
    *args: str, cwd: Path, tracking: Path | None = None, columns: int = 200, timeout: int = 600
) -> subprocess.CompletedProcess[str]:
    """``gcurriculum ARGS`` in ``cwd``, tracking into the SQLite store ``tracking`` (None: the
    command's own default), its output ``columns`` wide."""
    env = {k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"}
    if tracking is not None:
        env["MLFLOW_TRACKING_URI"] = f"sqlite:///{tracking}"
    return subprocess.run(
        [sys.executable, "-m", "flows.cli", *args],
        cwd=cwd,
        env={**env, "COLUMNS": str(columns)},
        capture_output=True,
        text=True,
        timeout=timeout,
    )
