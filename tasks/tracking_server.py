"""A local MLflow tracking server for the duration of a parallel job.

Many processes writing one SQLite file directly wait on each other's write locks, and past
SQLite's timeout fail with "database is locked" (a new store's creation, which raced too, is
serialised by `tasks.tracking_client.ready_uri`). When a job fans out over more than one
process and ``MLFLOW_TRACKING_URI`` is a SQLite database (the default ``mlflow.db``),
`serving` starts ``mlflow server`` on 127.0.0.1 over that same database and artifact
directory, points ``MLFLOW_TRACKING_URI`` at it (worker processes started afterwards inherit
it), and stops it afterwards: every write goes through one server process.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
import urllib.request
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from gc_lib.system.ports import free_port
from tasks.tracking_client import ready_uri
from tasks.tracking_store import is_sqlite

STARTUP_SECONDS = 90


def _wait_healthy(url: str, process: subprocess.Popen[bytes], log: Path) -> None:
    deadline = time.monotonic() + STARTUP_SECONDS
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise RuntimeError(f"mlflow server exited with {process.returncode}; see {log}")
        try:
            with urllib.request.urlopen(f"{url}/health", timeout=2) as response:
                if response.status == 200:
                    return
        except OSError:
            time.sleep(0.5)
    process.terminate()
    raise RuntimeError(f"mlflow server did not answer within {STARTUP_SECONDS} s; see {log}")


@contextmanager
def serving(log_dir: Path) -> Iterator[str]:
    """Yield the tracking URI to use: a local server over the SQLite store (started here and
    stopped on exit), or the configured URI unchanged when it is already a server."""
    uri = ready_uri()  # created here, not by the server beside a process opening it too
    if not is_sqlite(uri):
        yield uri
        return
    database = Path(uri.removeprefix("sqlite:///"))
    artifacts = database.parent / "mlruns"
    port = free_port()
    log_dir.mkdir(parents=True, exist_ok=True)
    log = log_dir / "mlflow-server.log"
    command = [
        sys.executable, "-m", "mlflow", "server",
        "--backend-store-uri", uri,
        # artifacts stay plain files that clients write themselves, so the store keeps working
        # without the server afterwards (a proxied mlflow-artifacts:/ location would not)
        "--default-artifact-root", artifacts.resolve().as_uri(), "--no-serve-artifacts",
        "--host", "127.0.0.1", "--port", str(port), "--workers", "1",
    ]  # fmt: skip
    with log.open("ab") as out:
        # MLflow's job runner (huey consumers) costs CPU at idle; nothing here uses it
        env = {**os.environ, "MLFLOW_SERVER_ENABLE_JOB_EXECUTION": "false"}
        process = subprocess.Popen(command, stdout=out, stderr=subprocess.STDOUT, env=env)
    url = f"http://127.0.0.1:{port}"
    previous = os.environ.get("MLFLOW_TRACKING_URI")
    try:
        _wait_healthy(url, process, log)
        os.environ["MLFLOW_TRACKING_URI"] = url
        yield url
    finally:
        if previous is None:
            os.environ.pop("MLFLOW_TRACKING_URI", None)
        else:
            os.environ["MLFLOW_TRACKING_URI"] = previous
        process.terminate()
        try:
            process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            process.kill()
