"""A lone run on one process and on two: the wall time each took, per phase, and whether the
records agree.

The same ``gcurriculum train`` (default: the demo preset's first 3 epochs, GC on LunarLander,
seed 0) runs with ``--cores 1`` and with ``--cores 2``, one after the other (``--repeats``
times, alternating), each in a fresh process with its own MLflow store and ephemeral Prefect
server under ``--dir``. With two processes epoch N is evaluated in a worker while the main
process searches and trains epoch N + 1, and the final test is split between them
(`flows.genetic_curriculum`). It prints, per variant, the command's wall time, the seconds of
each phase summed over the epochs (search, training, evaluation, as the records hold them), the
epochs' wall seconds (`EpochRecord.wall_seconds`), the time outside the epochs (start, final
test, registration), and the ratio two / one; then whether every epoch's record and the final
test are identical between the variants (timings aside). The issue's target: ratio <= 0.65 on
2 cores. Before each run, and after the last, it measures how much the second CPU adds at that
moment (`two_cpu_speedup`): on this project's virtual machines the two CPUs sometimes behave
like one physical core's two threads, and no split can then reach 0.65.

Run it on a machine with nothing else running: a run that finds the second core claimed by
another process falls back to one process by itself, but ``--cores 2`` is asked explicitly
here, so the two would share the cores with whatever else runs. The record (``--out``) names
the CPU.

    python perf/lone_run.py --out docs/results/lone-run/2026-12-24.json
    python perf/lone_run.py --epochs 2 --preset smoke        # a quick look
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from gc_lib.results.run_store import RunStore
from gc_lib.system.host import host_description
from gc_lib.system.threads import free_cpus, machine_cpus
from schemas.results import without_timings


def _train(directory: Path, cores: int, args: argparse.Namespace) -> dict[str, Any]:
    """One ``gcurriculum train`` on ``cores`` processes in a fresh ``directory``."""
    shutil.rmtree(directory, ignore_errors=True)
    directory.mkdir(parents=True)
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PREFECT_API", "MLFLOW_"))}
    env["MLFLOW_TRACKING_URI"] = f"sqlite:///{directory / 'mlflow.db'}"
    env["PREFECT_HOME"] = str(directory / "prefect")
    command = [sys.executable, "-m", "gcurriculum", "train", "--preset", args.preset]
    command += ["--epochs", str(args.epochs), "--seed", str(args.seed), "--cores", str(cores)]
    command += ["--no-register", "--run-dir", "run"]
    start = time.perf_counter()
    done = subprocess.run(command, cwd=directory, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if done.returncode != 0:
        sys.exit(f"cores {cores}: exit {done.returncode}\n{done.stderr[-3000:]}")
    manifest = json.loads(RunStore(directory / "run").manifest_path.read_text())
    epochs = manifest["epochs"]
    phases = {
        "search": sum(e["ga"]["seconds"] for e in epochs),
        "training": sum(e["train"]["seconds"] for e in epochs),
        "evaluation": sum(e["eval_seconds"] for e in epochs),
        "epochs_wall": sum(e["wall_seconds"] for e in epochs),
    }
    phases["outside_epochs"] = wall - phases["epochs_wall"]
    return {"cores": cores, "wall": wall, **phases, "manifest": manifest}


SPIN = """
import os, sys, time
os.sched_setaffinity(0, {int(sys.argv[1])})
start = time.perf_counter()
x = 0
for i in range(12_000_000):
    x += i * i
print(time.perf_counter() - start)
"""


def _spins(cpus: list[int]) -> list[float]:
    """The seconds the same pure-Python loop took on each of ``cpus``, all started at once."""
    spins = [
        subprocess.Popen([sys.executable, "-c", SPIN, str(cpu)], stdout=subprocess.PIPE, text=True)
        for cpu in cpus
    ]
    return [float(spin.communicate()[0]) for spin in spins]


def two_cpu_speedup() -> dict[str, Any]:
    """How much the machine's second CPU adds at this moment: the same loop on each of the
    first two CPUs alone, then on both at once; the speedup is the time of the two alone
    (one after the other) over the time of the two together. 2.0 for two independent cores;
    less where the two share a physical core or the host is busy (seen here: 1.21-2.16 within
    minutes; above 2 the CPUs' clocks moved during the probe). A perfectly split run cannot
    beat a ratio of 1 / speedup."""
    cpus = machine_cpus()[:2]
    alone = [_spins([cpu])[0] for cpu in cpus]
    together = _spins(cpus)
    return {"alone": alone, "together": together, "speedup": sum(alone) / max(together)}


def _row(label: str, runs: list[dict[str, Any]]) -> str:
    keys = ("wall", "search", "training", "evaluation", "epochs_wall", "outside_epochs")
    return (
        f"| {label} | "
        + " | ".join(f"{statistics.median(r[k] for r in runs):.0f}" for k in keys)
        + " |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="demo")
    parser.add_argument("--epochs", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--dir", type=Path, default=Path("/tmp/gcurriculum-lone-run"))
    parser.add_argument("--out", type=Path, help="Write the record (JSON) here.")
    args = parser.parse_args()
    claimed = len(machine_cpus()) - len(free_cpus())
    if claimed:
        print(f"warning: {claimed} CPU(s) claimed by other gcurriculum processes", flush=True)
    runs: dict[int, list[dict[str, Any]]] = {1: [], 2: []}
    speedups: list[dict[str, Any]] = []
    for repeat in range(args.repeats):
        for cores in (1, 2):
            speedups.append(two_cpu_speedup())
            run = _train(args.dir / f"cores{cores}-{repeat}", cores, args)
            runs[cores].append(run)
            print(
                f"repeat {repeat + 1}, {cores} process(es): {run['wall']:.0f} s "
                f"(two-CPU speedup before it: {speedups[-1]['speedup']:.2f})",
                flush=True,
            )
    speedups.append(two_cpu_speedup())
    reference = runs[1][0]["manifest"]
    identical = all(
        without_timings(r["manifest"]["epochs"]) == without_timings(reference["epochs"])
        and without_timings(r["manifest"]["final_test"]) == without_timings(reference["final_test"])
        for rs in runs.values()
        for r in rs
    )
    ratio = statistics.median(r["wall"] for r in runs[2]) / statistics.median(
        r["wall"] for r in runs[1]
    )
    host = host_description()
    print(f"\n{args.preset} preset, {args.epochs} epochs, seed {args.seed}; {host}")
    print(f"{len(machine_cpus())} CPUs; median of {args.repeats}; seconds\n")
    print("| processes | wall | search | training | evaluation | epochs' wall | outside epochs |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    print(_row("1", runs[1]))
    print(_row("2", runs[2]))
    print(f"\nratio two / one: {ratio:.2f}; records identical: {identical}")
    measured = [s["speedup"] for s in speedups]
    print(
        f"two-CPU speedup of a plain loop, before each run and after the last: "
        f"{min(measured):.2f}-{max(measured):.2f} (median {statistics.median(measured):.2f}; "
        f"a perfectly split run's ratio at that speedup: {1 / statistics.median(measured):.2f})"
    )
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        record = {
            "command": " ".join(["python", "perf/lone_run.py", *sys.argv[1:]]),
            "host": host,
            "cpus": len(machine_cpus()),
            "preset": args.preset,
            "epochs": args.epochs,
            "seed": args.seed,
            "ratio": ratio,
            "identical": identical,
            "two_cpu_speedups": speedups,
            "runs": [
                {k: v for k, v in r.items() if k != "manifest"}
                | {
                    "epochs": [
                        {
                            "epoch": e["epoch"],
                            "search": e["ga"]["seconds"],
                            "training": e["train"]["seconds"],
                            "training_cpu": e["train"]["cpu_seconds"],
                            "evaluation": e["eval_seconds"],
                            "wall": e["wall_seconds"],
                        }
                        for e in r["manifest"]["epochs"]
                    ]
                }
                for rs in runs.values()
                for r in rs
            ],
        }
        args.out.write_text(json.dumps(record, indent=2) + "\n")
    if not identical:
        sys.exit("the records differ")


if __name__ == "__main__":
    main()
