"""Scaling of `gcurriculum compare` on Prefect's Dask task runner: one worker vs two.

The same small grid (4 runs: base and gc-generation, seeds 0 and 1, LunarLander, 2 epochs of
6000 steps, [32, 32] nets) twice, in fresh directories: with ``workers=1`` (one after the
other) and ``workers=2`` (a local Dask cluster of two single-threaded processes; a local MLflow
tracking server takes the writes). Prints both wall times and their ratio (target >= 1.7 on 2
idle cores); the two tables must be equal.

    python benchmarks/compare_scaling.py [--workers 2]
    set -a; . .stack/stack.env; set +a                  # on the stack (gcurriculum stack up)
    python benchmarks/compare_scaling.py --tracking-uri "$MLFLOW_TRACKING_URI"
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import flows  # noqa: F401  (quiet Prefect defaults)
from flows.compare import compare_methods
from gc_lib.results.run_store import RunStore
from schemas import metrics as M
from schemas.config import CompareConfig, Variant

SPEC = CompareConfig(
    benchmark="lunar-lander",
    methods=["base"],
    variants=[
        Variant(label="gc-generation", method="gc", overrides={"ga.consumption": "generation"})
    ],
    seeds=2,
    preset="smoke",
    overrides={
        "epochs": 2,
        "steps_per_epoch": 6000,
        "agent.net_arch": [32, 32],
        "test_set_size": 50,
        "validation_set_size": 0,
        "final_test_set_size": 0,
        "render_failures": 0,
        "ga.population_size": 50,
        "ga.curriculum_size": 50,
        "env.max_episode_steps": 400,
    },
)


def timed(workers: int, root: Path, tracking_uri: str | None) -> tuple[float, float, list[dict]]:
    """Wall seconds of the grid, the seconds its runs' epochs took (GA + training +
    evaluation, summed over runs), and its table rows."""
    os.environ["MLFLOW_TRACKING_URI"] = tracking_uri or f"sqlite:///{root / 'mlflow.db'}"
    start = time.perf_counter()
    summary = compare_methods(SPEC, str(root / "cmp"), workers=workers)
    seconds = time.perf_counter() - start
    epochs = sum(
        e.metrics()[M.EPOCH_SECONDS]
        for run_dir in sorted((root / "cmp").glob("*-seed*"))
        for e in RunStore(run_dir).read_manifest().epochs
    )
    return seconds, epochs, [r.model_dump(exclude={"run_ids"}) for r in summary.rows]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument(
        "--tracking-uri",
        help="Track both grids there (e.g. the stack's MLflow server, with PREFECT_API_URL "
        "at its Prefect server); default: a fresh SQLite store per grid.",
    )
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as one, tempfile.TemporaryDirectory() as many:
        serial, work_serial, rows_serial = timed(1, Path(one), args.tracking_uri)
        parallel, work_parallel, rows_parallel = timed(args.workers, Path(many), args.tracking_uri)
    print(f"1 worker: {serial:.1f} s; {args.workers} workers: {parallel:.1f} s")
    print(f"speed-up: {serial / parallel:.2f} (target >= 1.7 with 2 workers on 2 idle cores)")
    print(f"tables equal: {rows_serial == rows_parallel}")
    # where the rest goes: runs slowed down by running side by side, and fixed costs
    print(
        f"epoch seconds summed over runs: {work_serial:.1f} (1 worker), {work_parallel:.1f} "
        f"({args.workers} workers): each run {work_parallel / work_serial:.2f}x as long"
    )
    print(
        f"not in epochs: {serial - work_serial:.1f} s (1 worker), "
        f"{parallel - work_parallel / args.workers:.1f} s ({args.workers} workers: cluster and "
        "tracking server start, flow runs, imbalance)"
    )


if __name__ == "__main__":
    main()
