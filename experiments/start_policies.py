"""Paired re-training against its start policies: each start's failure rate on the final test's
held-out scenarios beside what every row made of it, and each row's paired change from its start.

The start policies are evaluated outside the comparison (`gcurriculum evaluate --checkpoint
START --episodes N --json`, one JSON line per start in a ``starts.jsonl``), as is one continued
run's last epoch: that check evaluation must equal the run's recorded final test, which shows
the evaluations ran on the same scenarios as the runs' final tests.
"""

from __future__ import annotations

import json
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from experiments.paired import paired_difference
from experiments.store import ExperimentStore
from gc_lib.results.run_store import RunStore
from schemas.config import CompareConfig


def start_report(
    starts: Sequence[str],
    rows: Sequence[str],
    evaluations: Sequence[dict[str, Any]],
    runs: Path,
    row_seeds: Mapping[str, Sequence[int]] | None = None,
) -> str:
    """The table for a comparison with ``starts`` (its spec's, in seed order) and ``rows``
    (labels) whose run records are in ``runs`` (``<row>-seed<k>``), from ``evaluations``:
    ``{"start": <name>, "result": ...}`` per start and one ``{"check": "<x>/<run>/epochs/<N>",
    "result": ...}`` (``result`` as `gcurriculum evaluate --json` prints it). A row without a
    run for a seed shows a dash there and leaves that start out of its differences; one whose
    ``row_seeds`` (the seeds the spec gives it; None: every start) leave a start out shows
    ``not run`` there, whatever run directory there is. Two starts of one name (run
    directories of one name in two experiments) are refused: their lines could not be told
    apart."""
    evaluated = {d["start"]: d["result"] for d in evaluations if "start" in d}
    (check,) = [d for d in evaluations if "check" in d]
    order = [ExperimentStore.start_name(s) for s in starts]
    for seed, name in enumerate(order):
        if name in order[:seed]:
            raise ValueError(
                f"starts: {starts[order.index(name)]!r} and {starts[seed]!r} are both named "
                f"{name!r}: starts.jsonl could not tell them apart (rename one's run directory)"
            )
    missing = [name for name in order if name not in evaluated]
    if missing:
        raise ValueError(f"starts.jsonl: no evaluation of start {missing[0]}")
    planned = {row: range(len(order)) if row_seeds is None else row_seeds[row] for row in rows}
    final: dict[tuple[str, int], float] = {}
    selected: dict[tuple[str, int], float] = {}
    for row in rows:
        for seed in planned[row]:
            directory = ExperimentStore(runs).run_dir(row, seed)
            if directory.is_dir():
                test = RunStore(directory).read_manifest().final_test
                if test is None:
                    raise ValueError(f"{directory}: not finished (no final test)")
                final[row, seed] = test.final.failure_rate
                selected[row, seed] = test.selected.failure_rate
    checked = RunStore(runs / Path(check["check"]).parts[1]).read_manifest().final_test
    if checked is None:
        raise ValueError(f"{check['check']}: its run is not finished (no final test)")
    rate = check["result"]["failure_rate"]
    lines = [
        f"check: {check['check']} re-evaluated {100 * rate:.2f} %, its record "
        f"{100 * checked.final.failure_rate:.2f} %: same scenarios "
        f"{rate == checked.final.failure_rate}",
        "",
        "| seed | start | start failures (%) | "
        + " | ".join(f"{row} final / selected" for row in rows)
        + " |",
        "|---:|---|---:|" + "---:|" * len(rows),
    ]
    for seed, name in enumerate(order):
        cells = [
            f"{100 * final[row, seed]:.2f} / {100 * selected[row, seed]:.2f}"
            if (row, seed) in final
            else "—"
            if seed in planned[row]
            else "not run"
            for row in rows
        ]
        start = 100 * evaluated[name]["failure_rate"]
        lines.append(f"| {seed} | {name} | {start:.2f} | " + " | ".join(cells) + " |")
    rates = [100 * evaluated[name]["failure_rate"] for name in order]
    lines += [
        "",
        f"starts: mean {sum(rates) / len(rates):.2f} %, {min(rates):.2f}-{max(rates):.2f} %",
        "",
        "row minus its start (percentage points): mean [95 % t-interval], fewer / more",
    ]
    for row in rows:
        for kind, values in (("final", final), ("selected", selected)):
            seeds = [s for s in range(len(order)) if (row, s) in values]
            if not seeds:
                continue
            d = paired_difference(
                [values[row, s] - evaluated[order[s]]["failure_rate"] for s in seeds]
            )
            interval = (
                "—"
                if d.ci_low is None or d.ci_high is None
                else f"[{100 * d.ci_low:+.2f}, {100 * d.ci_high:+.2f}]"
            )
            lines.append(
                f"  {row} {kind}: {100 * d.mean:+.2f} {interval}, {d.fewer} / {d.more} "
                f"of {len(seeds)}"
            )
    return "\n".join(lines) + "\n"


def folder_report(folder: Path) -> str:
    """`start_report` of an experiment folder: its ``spec.toml`` (starts; rows: the methods,
    then the variants' labels, each with its seeds), ``starts.jsonl`` and ``runs/``."""
    store = ExperimentStore(folder)
    spec = CompareConfig.model_validate(tomllib.loads(store.spec_path.read_text()))
    lines = store.starts_path.read_text().splitlines()
    seeds = {row.label: spec.seeds_of(row) for row in spec.rows()}
    return start_report(
        spec.starts, spec.labels(), [json.loads(x) for x in lines], store.records.root, seeds
    )
