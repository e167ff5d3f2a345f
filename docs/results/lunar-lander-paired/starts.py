"""The paired experiment's start policies against what re-training made of them.

Reads ``starts.jsonl`` (written by ``starts.sh``: each start policy on the 2500 scenarios of the
final test, and one continued run re-evaluated as a check that they are the same scenarios) and
the run records in ``runs/``; prints, per start, its failure rate and each row's final and
selected failure rate, then each row's paired difference from the start.

    python docs/results/lunar-lander-paired/starts.py
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

from gc_lib.results.paired import paired_difference
from gc_lib.results.run_store import RunStore

HERE = Path(__file__).parent


def main() -> None:
    spec = tomllib.loads((HERE / "spec.toml").read_text())
    lines = [json.loads(line) for line in (HERE / "starts.jsonl").read_text().splitlines()]
    starts = {d["start"]: d["result"] for d in lines if "start" in d}
    (check,) = [d for d in lines if "check" in d]
    order = [Path(s).parts[2] for s in spec["starts"]]  # runs/demo-candidates/<run>/epochs/N
    rows = ["base", "gc", *[v["label"] for v in spec.get("variants", [])]]
    final: dict[tuple[str, int], float] = {}
    selected: dict[tuple[str, int], float] = {}
    for row in rows:
        for seed in range(len(order)):
            directory = HERE / "runs" / f"{row}-seed{seed}"
            if directory.is_dir():
                test = RunStore(directory).read_manifest().final_test
                assert test is not None, directory
                final[row, seed] = test.final.failure_rate
                selected[row, seed] = test.selected.failure_rate
    record = RunStore(HERE / "runs" / "base-seed0").read_manifest().final_test
    assert record is not None
    same = check["result"]["failure_rate"] == record.final.failure_rate
    print(
        f"check: {check['check']} re-evaluated {100 * check['result']['failure_rate']:.2f} %, "
        f"its record {100 * record.final.failure_rate:.2f} %: same scenarios {same}\n"
    )
    header = " | ".join(f"{row} final / selected" for row in rows)
    print(f"| seed | start | start failures (%) | {header} |")
    print("|---:|---|---:|" + "---:|" * len(rows))
    for seed, name in enumerate(order):
        cells = [
            f"{100 * final[row, seed]:.2f} / {100 * selected[row, seed]:.2f}"
            if (row, seed) in final
            else "—"
            for row in rows
        ]
        start = 100 * starts[name]["failure_rate"]
        print(f"| {seed} | {name} | {start:.2f} | " + " | ".join(cells) + " |")
    rates = [100 * starts[name]["failure_rate"] for name in order]
    print(f"\nstarts: mean {sum(rates) / len(rates):.2f} %, {min(rates):.2f}-{max(rates):.2f} %")
    print("\nrow minus its start (percentage points): mean [95 % t-interval], fewer / more")
    for row in rows:
        for kind, values in (("final", final), ("selected", selected)):
            seeds = [s for s in range(len(order)) if (row, s) in values]
            d = paired_difference(
                [values[row, s] - starts[order[s]]["failure_rate"] for s in seeds]
            )
            print(
                f"  {row} {kind}: {100 * d.mean:+.2f} [{100 * d.ci_low:+.2f}, "
                f"{100 * d.ci_high:+.2f}], {d.fewer} / {d.more} of {len(seeds)}"
            )


if __name__ == "__main__":
    main()
