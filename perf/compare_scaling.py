"""Scaling of `gcurriculum compare` on Prefect's Dask task runner: one worker vs two, against
what two independent processes reach on the same machine in the same run.

0. The bare cores: two pure-Python busy loops side by side against one alone; then two bare
   trainings (``training_throughput.py``'s demo case, no Prefect, MLflow or Dask) against one.
1. The grid of ``perf/compare_scaling.toml`` (base and gc-generation, seeds 0 and 1 or
   ``--seeds``; LunarLander with engine failures, SBX SAC [64, 64] with 8 fused updates,
   ``--epochs`` epochs of 10 000 steps) twice, each a fresh ``gcurriculum compare`` process in
   a fresh directory, as a user runs it: ``--workers 1`` (one after the other) and
   ``--workers 2`` (a local Dask cluster of two single-threaded processes; a local MLflow
   tracking server takes the writes). The two tables must be equal. Where the CPU of the
   parallel grid went: every process of its tree, by part (workers, Prefect server, MLflow
   server, the compare process), against what the cores had.
2. The ceiling: the same work as two independent ``gcurriculum train`` lanes side by side
   (each a shell running its runs one after the other, the runs split as evenly as the
   1-worker grid's run seconds allow), against the runs one after the other: the speed-up
   two processes reach with nothing between them.
   Both speed-ups are also given at equal run lengths: the machine's speed drifts by tens of
   percent within minutes, so wall seconds are scaled by the runs' own (epoch) seconds, which
   leaves what orchestration and uneven lanes cost.
3. Idle CPU of an MLflow server (SQLite store) over 30 s, with its job execution on (MLflow's
   default) and off (what the project's servers run with).

Each step runs in processes of its own (an earlier version trained the one-worker grid inside
this script, whose claimed CPU and pinned Prefect server then slowed every later step).

    python perf/compare_scaling.py [--workers 2] [--epochs 3] [--seeds 2] [--logs DIR]
    set -a; . .stack/client.env; set +a                 # on the stack (gcurriculum stack up)
    python perf/compare_scaling.py --tracking-uri "$MLFLOW_TRACKING_URI"
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import subprocess
import sys
import tempfile
import threading
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

from experiments.design import run_configs
from experiments.store import ExperimentStore
from gc_lib.results.run_store import RunStore
from gc_lib.system.ports import free_port
from schemas import metrics as M
from schemas.config import CompareConfig

SPEC_FILE = Path(__file__).with_suffix(".toml")


def spec(epochs: int, seeds: int) -> CompareConfig:
    data = tomllib.loads(SPEC_FILE.read_text())
    data["overrides"]["epochs"] = epochs
    data["seeds"] = seeds
    return CompareConfig.model_validate(data)


def timed(
    workers: int,
    epochs: int,
    seeds: int,
    root: Path,
    tracking_uri: str | None,
    logs: Path | None = None,
) -> tuple[float, dict[str, float], str, dict[str, float]]:
    """Wall seconds of one ``gcurriculum compare`` process over the grid, the seconds each
    run's epochs took (GA + training + evaluation; by run directory name), its table, and the
    CPU seconds of its process tree by part (`CpuMeter`). ``logs``: keep its log there."""
    env = {
        **os.environ,
        "MLFLOW_TRACKING_URI": tracking_uri or f"sqlite:///{root / 'mlflow.db'}",
        "PREFECT_HOME": str(root / "prefect"),
    }
    command = [
        sys.executable, "-m", "gcurriculum", "compare", "--spec", str(SPEC_FILE),
        "--set", f"epochs={epochs}", "--seeds", str(seeds), "--dir", str(root / "cmp"),
        "--workers", str(workers),
    ]  # fmt: skip
    start = time.perf_counter()
    process = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    meter = CpuMeter(process.pid)
    meter.start()
    _, stderr = process.communicate()
    seconds = time.perf_counter() - start
    meter.stop()
    if logs is not None:
        logs.mkdir(parents=True, exist_ok=True)
        (logs / f"compare-{workers}-workers.log").write_bytes(stderr)
    if process.returncode:
        raise RuntimeError(f"compare exited with {process.returncode}: {stderr.decode()[-2000:]}")
    epoch_seconds = run_seconds(root / "cmp")
    table = ExperimentStore(root / "cmp").results_path.read_text().replace(str(root), "ROOT")
    return seconds, epoch_seconds, table, meter.by_part()


def run_seconds(directory: Path) -> dict[str, float]:
    """The seconds each run under ``directory`` spent in its epochs, by run directory name."""
    return {
        run_dir.name: sum(
            e.metrics()[M.EPOCH_SECONDS] for e in RunStore(run_dir).read_manifest().epochs
        )
        for run_dir in sorted(directory.glob("*-seed*"))
    }


def balanced_lanes(seconds: dict[str, float], lanes: int = 2) -> list[list[str]]:
    """The runs split into ``lanes`` as evenly as their ``seconds`` allow (longest first,
    each to the lane with least so far: exact for four runs on two lanes)."""
    split: list[list[str]] = [[] for _ in range(lanes)]
    totals = [0.0] * lanes
    for name in sorted(seconds, key=lambda n: -seconds[n]):
        lane = totals.index(min(totals))
        split[lane].append(name)
        totals[lane] += seconds[name]
    return split


@dataclass(frozen=True)
class Proc:
    """A process as /proc/PID/stat and cmdline show it."""

    ppid: int
    pgrp: int
    cpu: float  # its own user + system CPU seconds (not its children's)
    command: str


def processes() -> dict[int, Proc]:
    """Every process of the machine, by PID."""
    found, ticks = {}, os.sysconf("SC_CLK_TCK")
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            command = (stat.parent / "cmdline").read_bytes().replace(b"\0", b" ").decode()
        except (OSError, UnicodeDecodeError):
            continue
        cpu = (int(fields[11]) + int(fields[12])) / ticks
        found[int(stat.parent.name)] = Proc(int(fields[1]), int(fields[2]), cpu, command)
    return found


def part(pid: int, root: int, command: str) -> str:
    """Which part of a ``compare`` job a process of its tree is."""
    if pid == root:
        return "compare process (flow engine, Dask scheduler)"
    if "mlflow" in command:
        return "MLflow tracking server"
    if "prefect" in command:
        return "Prefect server"
    if "multiprocessing" in command or "distributed" in command:
        return "Dask workers (the runs)"
    return "other"


class CpuMeter(threading.Thread):
    """Polls the CPU seconds of every process descended from ``root`` every ``every`` seconds
    (a process that ends between two polls loses what it used since the last one)."""

    def __init__(self, root: int, every: float = 0.5) -> None:
        super().__init__(daemon=True)
        self.root, self.every = root, every
        self.seen: dict[int, tuple[str, float]] = {}
        self.done = threading.Event()

    def run(self) -> None:
        while not self.done.is_set():
            table = processes()
            tree = {self.root}
            grew = True
            while grew:
                more = {pid for pid, p in table.items() if p.ppid in tree} - tree
                tree |= more
                grew = bool(more)
            for pid in tree & table.keys():
                # named when first seen: a process that has exited (a zombie until reaped)
                # has an empty command line
                name = self.seen[pid][0] if pid in self.seen else None
                name = name or part(pid, self.root, table[pid].command)
                self.seen[pid] = (name, table[pid].cpu)
            self.done.wait(self.every)

    def stop(self) -> None:
        self.done.set()
        self.join()

    def by_part(self) -> dict[str, float]:
        totals: dict[str, float] = {}
        for name, cpu in self.seen.values():
            totals[name] = totals.get(name, 0.0) + cpu
        return dict(sorted(totals.items(), key=lambda item: -item[1]))


def _train_commands(grid: CompareConfig, root: Path) -> dict[str, list[str]]:
    """The grid's runs as ``gcurriculum train`` commands, by run directory name."""

    commands = {}
    for config in run_configs(grid):
        overrides = [f"{key}={value}" for key, value in _overrides(grid, config).items()]
        command = [
            sys.executable, "-m", "gcurriculum", "train", "--method", config.method,
            "--preset", "smoke", "--seed", str(config.seed), "--no-register",
            "--run-dir", str(ExperimentStore(root).run_dir_of(config)),
        ]  # fmt: skip
        for override in overrides:
            command += ["--set", override]
        commands[ExperimentStore.run_name(config.name, config.seed)] = command
    return commands


def _overrides(grid: CompareConfig, config) -> dict[str, object]:
    row = next(r for r in grid.rows() if r.label == config.name)
    values = {**grid.overrides, **row.overrides}
    if row.label != row.method:
        values["label"] = row.label
    return {k: json.dumps(v) if not isinstance(v, str) else v for k, v in values.items()}


def independent(
    grid: CompareConfig, root: Path, lanes: list[list[str]]
) -> tuple[float, float, dict[str, float], dict[str, float]]:
    """The grid's runs as independent ``gcurriculum train`` processes: wall seconds one after
    the other in one lane, and as the two ``lanes`` side by side (each a shell running its
    runs one after the other); and each run's epoch seconds in both."""
    commands = _train_commands(grid, root / "serial")
    env = {**os.environ, "MLFLOW_TRACKING_URI": f"sqlite:///{root / 'serial.db'}"}
    start = time.perf_counter()
    for command in commands.values():
        subprocess.run(command, env=env, check=True, capture_output=True)
    serial = time.perf_counter() - start
    commands = _train_commands(grid, root / "lanes")
    start = time.perf_counter()
    processes = []
    for lane, names in enumerate(lanes):
        lane_env = {**os.environ, "MLFLOW_TRACKING_URI": f"sqlite:///{root / f'lane{lane}.db'}",
                    "PREFECT_HOME": str(root / f"prefect-{lane}")}  # fmt: skip
        script = " && ".join(shlex.join(commands[name]) for name in names)
        processes.append(
            subprocess.Popen(
                ["sh", "-c", script],
                env=lane_env,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        )
    for process in processes:
        assert process.wait() == 0
    side_by_side = time.perf_counter() - start
    return serial, side_by_side, run_seconds(root / "serial"), run_seconds(root / "lanes")


def idle_cpu(root: Path, job_execution: bool, seconds: float = 30.0) -> float:
    """CPU seconds an idle ``mlflow server`` (and its children) uses in ``seconds``."""
    port = free_port()
    env = {**os.environ, "MLFLOW_SERVER_ENABLE_JOB_EXECUTION": str(job_execution).lower()}
    server = subprocess.Popen(
        [str(Path(sys.executable).with_name("mlflow")), "server", "--backend-store-uri",
         f"sqlite:///{root / f'idle-{job_execution}.db'}", "--host", "127.0.0.1",
         "--port", str(port)],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
    )  # fmt: skip
    try:
        time.sleep(20)  # started and settled
        before = _tree_cpu(server.pid)
        time.sleep(seconds)
        return _tree_cpu(server.pid) - before
    finally:
        os.killpg(server.pid, 15)
        server.wait(timeout=60)


def _tree_cpu(pgrp: int) -> float:
    """User + system CPU seconds of the process group ``pgrp`` (a server started in a session
    of its own, and the processes it started)."""
    return sum(p.cpu for p in processes().values() if p.pgrp == pgrp)


BUSY_LOOP = "n = 0\nfor i in range(60_000_000):\n    n += i\n"
"""Pure Python, no memory traffic to speak of: what two processes reach on the bare cores."""


def raw_ceiling() -> float:
    """Speed-up of two single-threaded busy-loop processes side by side over one alone (2.0
    on two independent cores; about 1.6 where two vCPUs are hyper-threads of one core)."""

    def run(copies: int) -> float:
        start = time.perf_counter()
        loops = [subprocess.Popen([sys.executable, "-c", BUSY_LOOP]) for _ in range(copies)]
        for loop in loops:
            assert loop.wait() == 0
        return time.perf_counter() - start

    one = run(1)
    return 2 * one / run(2)


def bare_training(steps: int = 20_000) -> float:
    """Two trainings with no orchestration around them (the demo's agent on SBX, 8 fused
    updates, each process claiming a core: ``training_throughput.py``'s case ``lunar-64``)
    side by side, against one alone: their mean training steps/s, as a ratio."""
    command = [
        sys.executable, str(Path(__file__).with_name("training_throughput.py")),
        "--child", "lunar-64", "sbx", "8", str(steps), "project",
    ]  # fmt: skip

    def rates(copies: int) -> list[float]:
        runs = [subprocess.Popen(command, stdout=subprocess.PIPE, text=True) for _ in range(copies)]
        outputs = [run.communicate()[0] for run in runs]
        assert all(run.returncode == 0 for run in runs)
        return [json.loads(out.strip().splitlines()[-1])["steps_per_second"] for out in outputs]

    alone = rates(1)[0]
    return sum(rates(2)) / 2 / alone


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--epochs", type=int, default=3, help="epochs of 10 000 steps per run")
    parser.add_argument(
        "--seeds", type=int, default=2, help="seeds of each of the two rows (2: four runs)"
    )
    parser.add_argument(
        "--tracking-uri",
        help="Track both grids there (e.g. the stack's MLflow server, with PREFECT_API_URL "
        "at its Prefect server); default: a fresh SQLite store per grid.",
    )
    parser.add_argument("--logs", type=Path, help="Keep each grid's compare log here.")
    args = parser.parse_args()
    print(f"bare cores: two busy-loop processes {raw_ceiling():.2f}x one")
    print(
        "bare trainings (no Prefect, MLflow or Dask): two side by side "
        f"{2 * bare_training():.2f}x one"
    )
    with tempfile.TemporaryDirectory() as one, tempfile.TemporaryDirectory() as many:
        serial, runs_serial, rows_serial, _ = timed(
            1, args.epochs, args.seeds, Path(one), args.tracking_uri, args.logs
        )
        parallel, runs_parallel, rows_parallel, cpu = timed(
            args.workers, args.epochs, args.seeds, Path(many), args.tracking_uri, args.logs
        )
    work_serial, work_parallel = sum(runs_serial.values()), sum(runs_parallel.values())
    print(f"1 worker: {serial:.1f} s; {args.workers} workers: {parallel:.1f} s")
    grid = serial / parallel
    print(f"speed-up: {grid:.2f} (target >= 1.8 with 2 workers on 2 idle cores)")
    print(f"tables equal: {rows_serial == rows_parallel}")
    print("run seconds (epochs; 1 worker / 2 workers): " + ", ".join(
        f"{name} {runs_serial[name]:.1f} / {runs_parallel[name]:.1f}" for name in runs_serial
    ))  # fmt: skip
    # where the rest goes: runs slowed down by running side by side, and fixed costs
    print(
        f"epoch seconds summed over runs: {work_serial:.1f} (1 worker), {work_parallel:.1f} "
        f"({args.workers} workers): each run {work_parallel / work_serial:.2f}x as long"
    )
    # the machine's speed drifts between the grids: the speed-up had each run taken as long in
    # both (wall seconds scaled by the runs' own seconds), which is what the grid's overhead
    # and its lanes' imbalance leave of the 2x
    equal_grid = grid * work_parallel / work_serial
    print(f"speed-up at equal run lengths: {equal_grid:.2f}")
    print(
        f"not in epochs: {serial - work_serial:.1f} s (1 worker), "
        f"{parallel - work_parallel / args.workers:.1f} s ({args.workers} workers: cluster and "
        "tracking server start, flow runs, imbalance)"
    )
    cores = os.cpu_count() or 1
    available = cores * parallel
    print(
        f"CPU seconds of the {args.workers}-worker job's processes ({cores} cores x "
        f"{parallel:.1f} s = {available:.1f} s): "
        + ", ".join(f"{name} {cpu:.1f}" for name, cpu in cpu.items())
        + f"; unused {available - sum(cpu.values()):.1f}"
    )
    lanes = balanced_lanes(runs_serial)
    with tempfile.TemporaryDirectory() as tmp:
        one_lane, two_lanes, alone, beside = independent(
            spec(args.epochs, args.seeds), Path(tmp), lanes
        )
        ceiling = one_lane / two_lanes
        slower = sum(beside.values()) / sum(alone.values())
        print(
            f"independent processes, lanes {' | '.join(' + '.join(lane) for lane in lanes)} "
            f"(as even as the 1-worker grid's run seconds allow): one lane {one_lane:.1f} s, "
            f"two lanes {two_lanes:.1f} s: speed-up {ceiling:.2f}, each run "
            f"{slower:.2f}x as long beside the other lane; "
            f"the grid's {grid:.2f} is {100 * grid / ceiling:.0f} % of it"
        )
        print(
            f"at equal run lengths: independent lanes {ceiling * slower:.2f}, the grid "
            f"{equal_grid:.2f} ({100 * equal_grid / (ceiling * slower):.0f} % of the lanes)"
        )
        on = idle_cpu(Path(tmp), True)
        off = idle_cpu(Path(tmp), False)
        print(f"idle mlflow server, CPU seconds in 30 s: job execution on {on:.2f}, off {off:.2f}")


if __name__ == "__main__":
    main()
