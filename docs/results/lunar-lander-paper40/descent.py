"""How the 40-epoch grid's finished policies come down: time to touchdown and touchdown speed.

gc's policies take longer episodes than base's (results.md's "Runs" table). The paper's reading
of LunarLander with engine failures: "a robust policy should keep the rate of descent to a
manageable level to maximize the possibility of landing even when a failure occurs". This
measures that. Each finished run's last-epoch policy replays the run's 500 per-epoch test
scenarios one by one (`gc_lib.rl.replay.replay_genome`) and each episode's touchdown is read
from its observations: the first step either leg touches the ground, the lander's downward
speed on the step before and its fastest descent before then (Box2D world units per second:
the observation's vertical speed times ``FPS / (VIEWPORT_H / SCALE / 2)``), and whether the
scenario's motor failure began before it.

    python docs/results/lunar-lander-paper40/descent.py --measure RUN_DIR...   # descent.jsonl
    python docs/results/lunar-lander-paper40/descent.py                        # the table

``--measure`` needs the run directories (the policies are not in the repository) and takes
a few minutes per run (3 of CPU time, 5 beside the running grid here); it replaces the measured
runs' lines in ``descent.jsonl``.
Without arguments the table is printed from ``descent.jsonl`` and the committed records
(``runs/``), which is what ``docs/results/rebuild.py`` checks. The replays run at the commit
that measures, not at e8032d2 that trained the grid; since 1ccbfcd a policy's action no longer
depends on the shape of its batch, so a replay can end otherwise than the recorded evaluation
did: the table says in how many of the 500 scenarios it did.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium.envs.box2d.lunar_lander import FPS, SCALE, VIEWPORT_H

from gc_lib.results.run_store import RunStore
from gc_lib.rl.agents import load_policy_file
from gc_lib.rl.policies import SB3Policy
from gc_lib.rl.replay import Replay, replay_genome
from gc_lib.system.threads import single_core

HERE = Path(__file__).parent
RECORD = HERE / "descent.jsonl"
SPEED = FPS / (VIEWPORT_H / SCALE / 2)
"""World units per second of the observation's vertical speed (gymnasium's LunarLander)."""
LEGS = (6, 7)
"""Observation entries of the two legs' ground contact."""


def touchdown(replay: Replay) -> dict[str, Any]:
    """An episode's touchdown: the first step a leg touches the ground (None: never), the
    downward speed on the step before it, the fastest descent before it (over the whole
    episode if it never touches down), and whether the motor failure began before it."""
    observations = np.asarray(replay.observations)
    contact = np.flatnonzero(observations[:, LEGS].max(axis=1) > 0)
    step = int(contact[0]) if len(contact) else None
    downward = -observations[:, 3] * SPEED
    speed = None if step is None else float(downward[max(step - 1, 0)])
    peak = float(downward[: step or None].max())
    failure_step = int(replay.scenario["failure_step"])
    return {
        "outcome": replay.outcome,
        "length": len(replay.rewards),
        "touchdown_step": step,
        "touchdown_speed": None if speed is None else round(speed, 4),
        "peak_speed": round(peak, 4),
        "motor": replay.scenario["failure_motor"],
        "failure_in_flight": step is None or failure_step < step,
    }


def measure(directory: Path) -> dict[str, Any]:
    """The last epoch's policy of the run in ``directory`` on its per-epoch test scenarios."""
    store = RunStore(directory)
    manifest = store.read_manifest()
    if manifest.final_test is None:
        raise SystemExit(f"descent.py: {directory} is not finished (no final test)")
    epoch = manifest.epochs[-1].epoch
    policy = SB3Policy(load_policy_file(store.policy_path(epoch)))
    episodes = []
    for index, genome in enumerate(store.read_test_set()):
        episodes.append({"scenario": index, **touchdown(replay_genome(genome, policy))})
    return {"run": directory.name, "epoch": epoch, "episodes": episodes}


def _median(values: list[float]) -> str:
    return f"{np.median(values):.0f}" if values else "—"


def _speed(values: list[float], q: float) -> str:
    return f"{np.quantile(values, q):.2f}" if values else "—"


def _row(name: str, episodes: list[dict[str, Any]], recorded: str) -> str:
    touched = [e for e in episodes if e["touchdown_step"] is not None]
    steps = [e["touchdown_step"] for e in touched]
    speeds = [e["touchdown_speed"] for e in touched]
    peaks = [e["peak_speed"] for e in episodes]
    failed = sum(e["outcome"] != "landed" for e in episodes)
    in_flight = [e for e in episodes if e["failure_in_flight"]]
    main = [e for e in in_flight if e["motor"] == "main_engine"]
    main_failed = sum(e["outcome"] != "landed" for e in main)
    return (
        f"| {name} | {len(episodes)} | {failed}{recorded} | {_median(steps)} "
        f"| {_speed(speeds, 0.5)} / {_speed(speeds, 0.9)} "
        f"| {_speed(peaks, 0.5)} / {_speed(peaks, 0.9)} "
        f"| {100 * len(in_flight) / len(episodes):.1f} | {len(main)} "
        f"| {100 * main_failed / len(main) if main else 0:.1f} |"
    )


def table(records: list[dict[str, Any]]) -> str:
    """Per run and per row (its committed manifest's config name, gc or base here: the runs'
    episodes pooled), from the measured records and, for each run, the failures its committed
    record lists for the same epoch."""
    header = [
        "Each finished run's last-epoch policy on its 500 per-epoch test scenarios, replayed; "
        "failed: the replays' failures (the record's for that epoch in brackets, and how many "
        "scenarios ended otherwise than recorded); touchdown: the first step a leg touches the "
        "ground; touchdown speed: the downward speed on the step before it; peak: the fastest "
        "descent before it (world units per second, median / 90th percentile); in flight: "
        "episodes whose motor failure began before touchdown (or that never touched down).",
        "",
        "| run | episodes | failed (record; differing) | touchdown step (median) "
        "| touchdown speed (median / 90th pct) | peak descent speed (median / 90th pct) "
        "| failure in flight (%) | main engine failing in flight | of those failed (%) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    rows: dict[str, list[dict[str, Any]]] = defaultdict(list)
    lines = []
    stores = {r["run"]: RunStore(HERE / "runs" / r["run"]) for r in records}
    row_of = {run: store.read_manifest().config.name for run, store in stores.items()}
    for record in sorted(records, key=lambda r: (row_of[r["run"]], r["run"])):
        store = stores[record["run"]]
        listed = set(store.read_test_failures(record["epoch"]))
        replayed = {e["scenario"] for e in record["episodes"] if e["outcome"] != "landed"}
        recorded = f" ({len(listed)}; {len(listed ^ replayed)})"
        name = f"{record['run']}, epoch {record['epoch']}"
        lines.append(_row(name, record["episodes"], recorded))
        rows[row_of[record["run"]]] += record["episodes"]
    pooled = [_row(f"**{row}**, pooled", episodes, "") for row, episodes in sorted(rows.items())]
    return "\n".join(header + lines + pooled) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--measure", nargs="+", type=Path, metavar="RUN_DIR")
    args = parser.parse_args()
    records = (
        [json.loads(line) for line in RECORD.read_text().splitlines()] if RECORD.exists() else []
    )
    if args.measure:
        single_core()
        for directory in args.measure:
            record = measure(directory)
            records = [r for r in records if r["run"] != record["run"]] + [record]
            RECORD.write_text("".join(json.dumps(r) + "\n" for r in records))
            print(f"descent.py: measured {directory}", file=sys.stderr)
        return
    print(table(records), end="")


if __name__ == "__main__":
    main()
