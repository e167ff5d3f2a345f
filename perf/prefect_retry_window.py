"""How long a run's Prefect client waits for a Prefect server that went away.

It brings up a stack of its own (`stack.Stack`, free ports on 127.0.0.1 only, in a temporary
folder) and, as a client of it with the credentials of ``client.env``, ``--trials`` times:

1. **Away for good**: one request answered (the client has connected once: Prefect's client
   retries refused connections only after that), then the Prefect server SIGKILLed and the
   same request made again: the seconds until it fails. This is the longest a Prefect server
   may stay away before a run's API call fails (and the task's own retry, then `gcurriculum
   resume`, take over: docs/faults.md).
2. **Back in time**: the server SIGKILLed, the request made, and `stack up` bringing the
   server back after ``--back-after`` seconds: whether the request then succeeds, and when.

Prefect's client (3.x, `prefect/client/base.py`) retries a request ``PREFECT_CLIENT_MAX_RETRIES``
times (5), waiting ``2 ** try`` seconds between tries with a jitter of
``PREFECT_CLIENT_RETRY_JITTER_FACTOR`` (0.2): 2 + 4 + 8 + 16 + 32 = 62 s on average. The
record (``--out``) names the CPU, the Prefect version and those settings.

    python perf/prefect_retry_window.py --out docs/results/faults/prefect-retry-window.json
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from gc_lib.system.host import host_description
from gc_lib.system.ports import free_port
from stack import Stack
from stack.credentials import read_env
from stack.processes import recorded_pid


def _kill_prefect(stack: Stack) -> None:
    pid = recorded_pid(stack.root / "pids" / "prefect.pid")
    assert pid is not None, "no Prefect server is running"
    os.killpg(pid, 9)
    while stack.status()["prefect"]:
        time.sleep(0.1)


def _restart(stack: Stack, after: float, started: float, restarted: list[float]) -> None:
    """`stack up` ``after`` seconds from now; when it was done (seconds from ``started``)."""
    time.sleep(after)
    stack.up(report=lambda line: None)
    restarted.append(round(time.monotonic() - started, 1))


def measure(stack: Stack, trials: int, back_after: float) -> dict[str, Any]:
    """Both experiments on a running stack, as a client of it (this process's environment)."""
    # Prefect's settings are read from the environment when Prefect is first imported: here,
    # after main() has set the stack's client settings
    from prefect.client.orchestration import get_client

    away: list[float] = []
    back: list[dict[str, Any]] = []
    for _ in range(trials):
        with get_client(sync_client=True) as client:
            client.read_flows(limit=1)  # connected once
            _kill_prefect(stack)
            started = time.monotonic()
            try:
                client.read_flows(limit=1)
                raise AssertionError("a request to a killed server succeeded")
            except Exception as error:  # what the run's task would see
                away.append(round(time.monotonic() - started, 1))
                print(f"away for good: failed after {away[-1]} s ({type(error).__name__})")
        stack.up(report=lambda line: None)
        with get_client(sync_client=True) as client:
            client.read_flows(limit=1)
            _kill_prefect(stack)
            restarted: list[float] = []
            started = time.monotonic()
            thread = threading.Thread(
                target=_restart, args=(stack, back_after, started, restarted), daemon=True
            )
            thread.start()
            try:
                client.read_flows(limit=1)
                outcome = "answered"
            except Exception as error:
                outcome = f"failed ({type(error).__name__})"
            waited = round(time.monotonic() - started, 1)
            thread.join(timeout=300)
        back.append({"outcome": outcome, "after_s": waited, "server_back_after_s": restarted})
        print(f"back after {restarted} s: the request {outcome} after {waited} s")
    return {"away_for_good_failed_after_s": away, "back_in_time": back}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=3)
    parser.add_argument("--back-after", type=float, default=20.0)
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="gc-prefect-retry-", dir="/tmp"))
    work.chmod(0o755)  # PostgreSQL, as the user postgres under root, passes through
    ports = {"postgres": free_port(), "prefect": free_port(), "mlflow": free_port()}
    stack = Stack(work / ".stack", ports)
    try:
        stack.up(report=lambda line: None)
        os.environ.update(read_env(stack.client_file))
        os.environ["PREFECT_HOME"] = str(work / "client-home")
        results = measure(stack, args.trials, args.back_after)
    finally:
        stack.down(report=lambda line: None)
        shutil.rmtree(work, ignore_errors=True)
    import prefect  # imported by measure() already, after the settings were set
    from prefect.settings import PREFECT_CLIENT_MAX_RETRIES, PREFECT_CLIENT_RETRY_JITTER_FACTOR

    record = {
        "command": " ".join(["python", "perf/prefect_retry_window.py", *sys.argv[1:]]),
        "host": host_description(),
        "prefect": prefect.__version__,
        "client_max_retries": PREFECT_CLIENT_MAX_RETRIES.value(),
        "client_retry_jitter_factor": PREFECT_CLIENT_RETRY_JITTER_FACTOR.value(),
        "back_after_s": args.back_after,
        **results,
    }
    print(json.dumps(record, indent=2))
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(record, indent=2) + "\n")
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
