"""What Dask's diagnostics cost the runs of a local cluster: the same training on two worker
processes with Dask's default settings and with `flows.cluster.LOCAL_CLUSTER_SETTINGS`.

Each case starts a `distributed.LocalCluster` as ``compare --workers 2`` does (two processes, one
thread each, `flows.cluster.dask_runner`'s arguments), trains on both workers at once the demo's
agent (SBX SAC [64, 64], 8 updates fused every 8 steps, random engine-failure scenarios as
``base`` trains; each worker claims a core, `gc_lib.system.threads.single_core`) for a warm-up
(JIT compilation included), then for ``--steps`` timed steps. During the timed steps it reads the
CPU seconds of each worker process (every thread: the training, XLA's, Dask's profiler, ticks
and monitors) and of this process (the scheduler and the nannies). The cases alternate
``--repeats`` times, so machine drift hits both alike.

    python perf/dask_overhead.py [--steps 20000] [--repeats 2]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import dask.config
from distributed import Client, LocalCluster

from flows.cluster import LOCAL_CLUSTER_SETTINGS, dask_runner


def train(warmup: int, steps: int, seed: int) -> tuple[float, float]:
    """On a worker: an agent trained ``warmup`` steps, then ``steps`` timed ones; returns the
    timed steps' wall seconds and this worker process's CPU seconds (every thread) meanwhile."""
    # here: this runs on a Dask worker, which imports the training stack itself
    import numpy as np
    from stable_baselines3.common.vec_env import DummyVecEnv

    from gc_lib.rl.agents import make_agent
    from gc_lib.rl.scenarios import ScenarioSampler
    from gc_lib.rl.schedules import RandomSchedule
    from gc_lib.rl.training import learn_steps, scheduled_env
    from gc_lib.system.threads import single_core
    from schemas.presets import build_config

    single_core()
    config = build_config("lunar-lander", "demo", method="base", seed=seed)
    schedule = RandomSchedule(ScenarioSampler(config.benchmark), np.random.default_rng(seed))
    vec = DummyVecEnv([lambda: scheduled_env(config, schedule)])
    model = make_agent(config.agent, vec, seed=seed)
    learn_steps(model, warmup, seed=seed, progress=None)
    cpu, start = time.process_time(), time.perf_counter()
    learn_steps(model, steps, seed=seed + 1, progress=None)
    return time.perf_counter() - start, time.process_time() - cpu


def case(settings: dict[str, object], steps: int, warmup: int) -> dict[str, float]:
    """One cluster under ``settings``: CPU seconds per 1000 timed steps of the workers, this
    process's CPU seconds per minute of the tasks, and the workers' mean training steps/s."""
    kwargs = dict(dask_runner(2, None).cluster_kwargs)
    with (
        dask.config.set(settings),
        LocalCluster(**kwargs, dashboard_address=None) as cluster,
        Client(cluster) as client,
    ):
        workers = list(client.scheduler_info()["workers"])
        cpu, start = time.process_time(), time.perf_counter()
        timed = client.gather(
            [
                client.submit(train, warmup, steps, i, workers=[w], pure=False)
                for i, w in enumerate(workers)
            ]
        )
        main_cpu, wall = time.process_time() - cpu, time.perf_counter() - start
    return {
        "worker_cpu_per_1000": 1000 * sum(c for _, c in timed) / (2 * steps),
        "main_cpu_per_minute": 60 * main_cpu / wall,
        "steps_per_second": statistics.mean(steps / s for s, _ in timed),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--warmup", type=int, default=6_000, help="after learning_starts 5000")
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    cases = {"Dask's defaults": {}, "LOCAL_CLUSTER_SETTINGS": dict(LOCAL_CLUSTER_SETTINGS)}
    results: dict[str, list[dict[str, float]]] = {name: [] for name in cases}
    for repeat in range(args.repeats):
        for name, settings in cases.items():
            row = case(settings, args.steps, args.warmup)
            results[name].append(row)
            print(f"[{repeat + 1}/{args.repeats}] {name:<24} {row}", file=sys.stderr)
    print(
        "\n| settings | worker CPU-s per 1000 steps | scheduler + nannies CPU-s per minute "
        "| training steps/s per worker |  (median, range)\n|---|---:|---:|---:|"
    )
    for name, rows in results.items():
        cells = []
        for key, digits in (
            ("worker_cpu_per_1000", 3),
            ("main_cpu_per_minute", 2),
            ("steps_per_second", 0),
        ):
            values = [r[key] for r in rows]
            cells.append(
                f"{statistics.median(values):.{digits}f} "
                f"[{min(values):.{digits}f}, {max(values):.{digits}f}]"
            )
        print(f"| {name} | " + " | ".join(cells) + " |")
    base, tuned = (statistics.median(r["worker_cpu_per_1000"] for r in results[n]) for n in cases)
    print(f"\nworker CPU per step with the settings: {tuned / base:.3f}x Dask's defaults")


if __name__ == "__main__":
    main()
