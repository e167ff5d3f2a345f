"""How long the committed runs' epochs took to train, and what the records say about why.

Reads every run manifest under ``--records`` (default ``docs/results``) whose config trains
``--steps`` steps per epoch with ``--arch`` networks, and prints one row per run: the CPU(s)
its manifest names (``hosts``; older records name none), its epochs' training seconds (the
first epoch apart: its first ``learning_starts`` steps are the warm-up's and make no update),
and, where the records hold it (`TrainStats.cpu_seconds`, recorded since 2026-12-24), the
share of the wall time the training process had a core for: about 1 on a core of its own,
well below 1 when another process shared it. Then the same grouped by CPU.

    python perf/training_spread.py
    python perf/training_spread.py --steps 20000 --arch 400,300
"""

from __future__ import annotations

import argparse
import json
import statistics
from collections import defaultdict
from pathlib import Path
from typing import Any

from gc_lib.results.run_store import RunStore


def _cpu(host: str) -> str:
    return host.split(";")[0]


def _runs(root: Path, steps: int, arch: list[int]) -> list[dict[str, Any]]:
    runs = []
    for path in sorted(root.rglob(RunStore(root).manifest_path.name)):
        try:
            manifest = json.loads(path.read_text())
            config = manifest["config"]
        except (OSError, ValueError, KeyError, TypeError):
            continue
        if config.get("steps_per_epoch") != steps or config["agent"]["net_arch"] != arch:
            continue
        epochs = manifest.get("epochs") or []
        if len(epochs) < 2:
            continue
        later = [e["train"]["seconds"] for e in epochs[1:]]
        shares = [
            e["train"]["cpu_seconds"] / e["train"]["seconds"]
            for e in epochs
            if e["train"].get("cpu_seconds") is not None and e["train"]["seconds"] > 0
        ]
        runs.append(
            {
                "run": str(path.parent.relative_to(root)),
                "cpus": sorted({_cpu(h) for h in manifest.get("hosts") or []}) or ["unrecorded"],
                "first": epochs[0]["train"]["seconds"],
                "later": later,
                "shares": shares,
            }
        )
    return runs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--records", type=Path, default=Path("docs/results"))
    parser.add_argument("--steps", type=int, default=10_000)
    parser.add_argument("--arch", default="400,300")
    args = parser.parse_args()
    arch = [int(n) for n in args.arch.split(",")]
    runs = _runs(args.records, args.steps, arch)
    print(f"{len(runs)} runs of {args.steps} steps per epoch, networks {arch}\n")
    print("| run | CPU | epoch 1 s | later epochs s: min, median, max | core share |")
    print("|---|---|---:|---:|---:|")
    by_cpu: dict[str, list[float]] = defaultdict(list)
    for run in runs:
        later = run["later"]
        share = f"{statistics.median(run['shares']):.2f}" if run["shares"] else "—"
        print(
            f"| {run['run']} | {' / '.join(run['cpus'])} | {run['first']:.0f} | "
            f"{min(later):.0f}, {statistics.median(later):.0f}, {max(later):.0f} | {share} |"
        )
        by_cpu[" / ".join(run["cpus"])].extend(later)
    print("\n| CPU(s) the runs name | epochs after the first | min | median | max |")
    print("|---|---:|---:|---:|---:|")
    for cpu, seconds in sorted(by_cpu.items()):
        print(
            f"| {cpu} | {len(seconds)} | {min(seconds):.0f} | {statistics.median(seconds):.0f} "
            f"| {max(seconds):.0f} |"
        )
    firsts = [run["first"] for run in runs]
    if firsts:
        print(
            f"\nfirst epochs (half of them warm-up, no update): {min(firsts):.0f}-"
            f"{max(firsts):.0f} s, median {statistics.median(firsts):.0f}"
        )


if __name__ == "__main__":
    main()
