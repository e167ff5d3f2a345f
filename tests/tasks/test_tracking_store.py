"""Two processes that open one new SQLite tracking store at the same moment both get it: its
creation (tables and MLflow's migrations) is done by one of them while the other waits."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

OPEN_AT_ONCE = """
import sys, time
from pathlib import Path
from tasks.tracking import client
Path(sys.argv[1]).write_text("")  # imported: ready
go = Path(sys.argv[2])
while not go.exists():
    time.sleep(0.005)
print(len(client().search_experiments()))
"""


def _wait_for(paths: list[Path], seconds: float) -> None:
    deadline = time.monotonic() + seconds
    while not all(p.exists() for p in paths):
        assert time.monotonic() < deadline, "the processes did not start"
        time.sleep(0.05)


def test_two_processes_opening_a_new_sqlite_store_at_once_both_succeed(tmp_path: Path) -> None:
    for attempt in range(2):  # without the lock, each try of this failed one of the two
        database = tmp_path / f"mlflow-{attempt}.db"
        go = tmp_path / f"go-{attempt}"
        ready = [tmp_path / f"ready-{attempt}-{i}" for i in range(2)]
        env = {**os.environ, "MLFLOW_TRACKING_URI": f"sqlite:///{database}"}
        processes = [
            subprocess.Popen(
                [sys.executable, "-c", OPEN_AT_ONCE, str(r), str(go)],
                env=env,
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
            )
            for r in ready
        ]
        _wait_for(ready, 300)
        go.write_text("")  # both start creating the store now
        for process in processes:
            out, err = process.communicate(timeout=300)
            assert process.returncode == 0, err[-2000:]
            assert out.split() == ["1"]  # MLflow's Default experiment, created once
