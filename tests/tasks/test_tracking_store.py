"""Two processes that open one new SQLite tracking store at the same moment both get it: its
creation (tables and MLflow's migrations) is done by one of them while the other waits."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

OPEN_AT_ONCE = """
import os, sys, time
from pathlib import Path
from tasks.tracking_client import client
root, name, attempts = Path(sys.argv[1]), sys.argv[2], int(sys.argv[3])
for attempt in range(attempts):  # a new store each time
    os.environ["MLFLOW_TRACKING_URI"] = f"sqlite:///{root / f'mlflow-{attempt}.db'}"
    (root / f"ready-{attempt}-{name}").write_text("")
    go = root / f"go-{attempt}"
    while not go.exists():
        time.sleep(0.005)
    print(len(client().search_experiments()), flush=True)
"""


def _wait_for(paths: list[Path], seconds: float) -> None:
    deadline = time.monotonic() + seconds
    while not all(p.exists() for p in paths):
        assert time.monotonic() < deadline, "the processes did not start"
        time.sleep(0.05)


def test_two_processes_opening_a_new_sqlite_store_at_once_both_succeed(tmp_path: Path) -> None:
    attempts = 2  # without the lock, each try of this failed one of the two
    processes = [
        subprocess.Popen(
            [sys.executable, "-c", OPEN_AT_ONCE, str(tmp_path), str(i), str(attempts)],
            env={k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"},
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for i in range(2)
    ]
    for attempt in range(attempts):
        _wait_for([tmp_path / f"ready-{attempt}-{i}" for i in range(2)], 300)
        (tmp_path / f"go-{attempt}").write_text("")  # both start creating the store now
    for process in processes:
        out, err = process.communicate(timeout=300)
        assert process.returncode == 0, err[-2000:]
        assert out.split() == ["1"] * attempts  # MLflow's Default experiment, created once
