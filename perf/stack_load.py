"""The stack under load: readers of the MLflow and Prefect APIs, and concurrent trainings.

It brings up a stack of its own (`stack.Stack`, free ports on 127.0.0.1 only, in a temporary
folder) and, for each MLflow auth cache setting asked (``--auth-cache`` seconds; 0 is MLflow's
default, every request hashing the password again):

1. **Readers**: ``M`` threads for ``--seconds`` each, every one in a loop of one authenticated
   MLflow ``experiments/search`` and one Prefect ``flow_runs/filter`` (the runner user's
   credentials and the Prefect auth string from ``client.env``): requests per second, latency
   percentiles per API, errors.
2. **Trainings** (first cache setting only): ``N`` smoke trainings at once
   (``gcurriculum train --preset smoke --epochs E``) against the stack, while ``--busy-readers``
   readers run: each run's wall time, its exit code, and whether MLflow holds every epoch's
   failure rate exactly once (no lost or doubled points); reader latency during them.

Everything is bounded: each phase stops by itself (readers after ``--seconds``, trainings after
``--training-timeout``), and the stack is taken down at the end. The record (``--out``) names
the CPU. Run it on a machine with nothing else running; it prints the table it records.

    python perf/stack_load.py --out docs/results/stack-load/2026-12-24.json
    python perf/stack_load.py --readers 1 5 --trainings 1 --seconds 5   # a quick look
"""

from __future__ import annotations

import argparse
import base64
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path
from typing import Any

from gc_lib.system.host import host_description
from gc_lib.system.ports import free_port
from stack import Stack
from stack.credentials import read_env


def _request(url: str, auth: str, data: bytes | None) -> int:
    request = urllib.request.Request(url, data=data)
    request.add_header("Authorization", f"Basic {base64.b64encode(auth.encode()).decode()}")
    if data is not None:
        request.add_header("Content-Type", "application/json")
    try:
        with urllib.request.urlopen(request, timeout=60) as response:
            response.read()
            return response.status
    except urllib.error.HTTPError as error:
        return error.code
    except (urllib.error.URLError, OSError):
        return 0


def _percentiles(values: list[float]) -> dict[str, float | None]:
    if not values:
        return {"p50_ms": None, "p95_ms": None, "p99_ms": None}
    ordered = sorted(values)

    def at(share: float) -> float:
        return round(1000 * ordered[min(len(ordered) - 1, int(share * len(ordered)))], 1)

    return {"p50_ms": at(0.50), "p95_ms": at(0.95), "p99_ms": at(0.99)}


def readers(client: dict[str, str], count: int, seconds: float) -> dict[str, Any]:
    """``count`` reader threads for ``seconds``: throughput, latency and errors per API."""
    mlflow = f"{client['MLFLOW_TRACKING_URI']}/api/2.0/mlflow/experiments/search?max_results=10"
    prefect = f"{client['PREFECT_API_URL']}/flow_runs/filter"
    runner = f"{client['MLFLOW_TRACKING_USERNAME']}:{client['MLFLOW_TRACKING_PASSWORD']}"
    apis = {
        "mlflow": (mlflow, runner, None),
        "prefect": (prefect, client["PREFECT_API_AUTH_STRING"], b'{"limit": 10}'),
    }
    latencies: dict[str, list[float]] = {name: [] for name in apis}
    errors = dict.fromkeys(apis, 0)
    lock = threading.Lock()
    stop = time.monotonic() + seconds

    def loop() -> None:
        while time.monotonic() < stop:
            for name, (url, auth, data) in apis.items():
                start = time.perf_counter()
                status = _request(url, auth, data)
                took = time.perf_counter() - start
                with lock:
                    latencies[name].append(took)
                    errors[name] += status != 200

    threads = [threading.Thread(target=loop, daemon=True) for _ in range(count)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=seconds + 120)
    return {
        name: {
            "requests": len(latencies[name]),
            "per_second": round(len(latencies[name]) / seconds, 1),
            "errors": errors[name],
            **_percentiles(latencies[name]),
        }
        for name in apis
    }


def trainings(
    stack: Stack, env: dict[str, str], count: int, args: argparse.Namespace, work: Path
) -> dict[str, Any]:
    """``count`` smoke trainings at once on the stack, ``args.busy_readers`` readers beside."""
    folder = work / f"trainings-{count}"
    folder.mkdir()
    command = [sys.executable, "-m", "gcurriculum", "train", "--preset", "smoke", "--no-register"]
    command += ["--epochs", str(args.epochs)]
    started = time.perf_counter()
    processes = [
        subprocess.Popen(
            [*command, "--seed", str(i), "--run-dir", str(folder / f"run{i}")],
            cwd=folder,
            env={**env, "PREFECT_HOME": str(folder / f"home{i}")},
            stdout=subprocess.DEVNULL,
            stderr=(folder / f"run{i}.log").open("w"),
        )
        for i in range(count)
    ]
    client = read_env(stack.client_file)
    busy: dict[str, Any] = {}
    watcher = threading.Thread(
        target=lambda: busy.update(readers(client, args.busy_readers, args.seconds)), daemon=True
    )
    watcher.start()
    walls, codes = [], []
    for process in processes:
        try:
            codes.append(
                process.wait(
                    timeout=max(1.0, args.training_timeout - (time.perf_counter() - started))
                )
            )
        except subprocess.TimeoutExpired:
            process.kill()
            codes.append(None)
        walls.append(round(time.perf_counter() - started, 1))
    watcher.join(timeout=args.seconds + 120)
    points = [_points(folder / f"run{i}", env) for i in range(count)]
    return {
        "trainings": count,
        "exit_codes": codes,
        "wall_s": walls,
        "epochs_logged_once": [p == list(range(1, args.epochs + 1)) for p in points],
        "readers_beside": busy,
    }


def _points(run_dir: Path, env: dict[str, str]) -> list[int] | None:
    """The epochs of the run's failure-rate history in MLflow (`tasks.tracking.logged_epochs`;
    None: the run has no manifest)."""
    check = (
        "import json\nfrom tasks.tracking import logged_epochs\n"
        f"print(json.dumps(logged_epochs({str(run_dir)!r})[0]))\n"
    )
    done = subprocess.run([sys.executable, "-c", check], env=env, capture_output=True, text=True)
    return json.loads(done.stdout.strip().splitlines()[-1]) if done.returncode == 0 else None


def _client_env(stack: Stack) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("MLFLOW_", "PREFECT_"))}
    return {**env, **read_env(stack.client_file)}


def measure(cache: int, args: argparse.Namespace, work: Path, with_trainings: bool) -> dict:
    root = work / f"stack-cache{cache}"
    ports = {"postgres": free_port(), "prefect": free_port(), "mlflow": free_port()}
    stack = Stack(root / ".stack", ports, auth_cache_seconds=cache)
    try:
        stack.up(report=lambda line: None)
        client = read_env(stack.client_file)
        result: dict[str, Any] = {"auth_cache_seconds": cache, "readers": {}}
        for count in args.readers:
            result["readers"][str(count)] = readers(client, count, args.seconds)
            print(f"cache {cache:>3} s  readers {count:>2}: {result['readers'][str(count)]}")
        if with_trainings:
            result["trainings"] = []
            for count in args.trainings:
                found = trainings(stack, _client_env(stack), count, args, work)
                result["trainings"].append(found)
                print(f"cache {cache:>3} s  trainings {count}: {found}")
        return result
    finally:
        stack.down(report=lambda line: None)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--readers", type=int, nargs="+", default=[1, 5, 10, 20])
    parser.add_argument("--trainings", type=int, nargs="+", default=[1, 2, 4])
    parser.add_argument("--auth-cache", type=int, nargs="+", default=[60, 0])
    parser.add_argument("--seconds", type=float, default=20.0, help="Per readers level.")
    parser.add_argument("--busy-readers", type=int, default=5)
    parser.add_argument("--epochs", type=int, default=3)
    parser.add_argument("--training-timeout", type=float, default=900.0)
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="gc-stack-load-", dir="/tmp"))
    work.chmod(0o755)  # PostgreSQL, as the user postgres under root, passes through
    try:
        results = [
            measure(cache, args, work, with_trainings=i == 0)
            for i, cache in enumerate(args.auth_cache)
        ]
    finally:
        shutil.rmtree(work, ignore_errors=True)
    record = {
        "command": " ".join(["python", "perf/stack_load.py", *sys.argv[1:]]),
        "host": host_description(),
        "seconds_per_level": args.seconds,
        "results": results,
    }
    medians = {
        r["auth_cache_seconds"]: statistics.median(
            v["mlflow"]["p50_ms"] for v in r["readers"].values() if v["mlflow"]["p50_ms"]
        )
        for r in results
    }
    print(f"median MLflow p50 over the reader levels, by auth cache seconds: {medians}")
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(record, indent=2) + "\n")
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
