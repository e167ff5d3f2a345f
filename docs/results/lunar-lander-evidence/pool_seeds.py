"""Pool the evidence experiment over all its seeds: the run records kept in this directory
(``runs/<label>-seed<k>/manifest.json``, copied from the run directories) together with the
seeds an earlier report printed but whose run directories were not kept (``results.md`` as
committed at a git revision, read with ``git show``).

    .venv/bin/python docs/results/lunar-lander-evidence/pool_seeds.py [--earlier ebdb96d]

writes ``pooled.md`` next to this file and prints it. What is exact and what is not:

- per-seed final and selected failure rates and selected epochs: exact (the earlier report
  prints every seed's value; 1000 test scenarios, so 0.1 % steps);
- rewards and the AUC were printed only as mean ± s.e.: for two seeds those are the two values
  m - s and m + s (which seed had which is lost, and nothing here needs it), for one seed the
  mean itself — exact to the printed precision (0.005); a row of more than two earlier seeds
  cannot be recovered and is refused.

A seed present in both sources is refused too (it would count twice).
"""

from __future__ import annotations

import argparse
import re
import subprocess
from pathlib import Path
from types import SimpleNamespace

from gc_lib.results.comparison import (
    comparison_curves,
    method_results,
    results_markdown,
    seed_estimate,
)
from gc_lib.results.run_store import RunStore
from schemas.results import MethodResult, RunSummary, SeedEstimate

HERE = Path(__file__).resolve().parent
REPORT = "docs/results/lunar-lander-evidence/results.md"
CURVE_ROWS = ("gc-generation", "base", "random-failure")
"""The rows the pooled curves show (every row is in the table)."""
_SINGLE_SE = (
    ("reward", 2, 1.0),
    ("failure_rate", 3, 0.01),
    ("selected_failure_rate", 5, 0.01),
    ("selected_reward", 8, 1.0),
    ("failure_auc", 9, 0.01),
)
"""Columns whose printed s.e. (a test-set error for a one-seed row) is kept for such a row."""
_VALUE = re.compile(r"^(-?[\d.]+) ± ([\d.]+)$")


def _mean_se(cell: str) -> tuple[float, float]:
    match = _VALUE.match(cell.strip())
    if match is None:
        raise ValueError(f"not 'mean ± s.e.': {cell!r}")
    return float(match[1]), float(match[2])


def _values(cell: str, seeds: int, scale: float = 1.0) -> list[float]:
    """The values of ``seeds`` seeds whose mean ± s.e. the cell prints."""
    mean, se = _mean_se(cell)
    if seeds == 1:
        return [mean * scale]
    if seeds == 2:
        return [(mean - se) * scale, (mean + se) * scale]
    raise ValueError(f"{seeds} seeds cannot be recovered from a mean ± s.e. ({cell!r})")


def _earlier_report(revision: str) -> str:
    return subprocess.run(
        ["git", "show", f"{revision}:{REPORT}"], check=True, capture_output=True, text=True
    ).stdout


def earlier_curves(text: str, steps_per_epoch: int = 10_000) -> list[SimpleNamespace]:
    """The earlier runs' per-epoch test failure rates and environment steps, from the report's
    per-run tables, shaped as the `RunSummary` fields `comparison_curves` reads."""
    runs = []
    for section in re.split(r"^## ", text, flags=re.M)[1:]:
        head = re.match(r"(\S+), seed (\d+) \(", section)
        if head is None:
            continue
        epochs = []
        for line in section.splitlines():
            cells = [c.strip() for c in line.strip("|").split("|")]
            if not line.startswith("|") or not cells[0].isdigit():
                continue
            epoch = int(cells[0])
            epochs.append(
                SimpleNamespace(
                    evaluation=SimpleNamespace(failure_rate=_mean_se(cells[1])[0] / 100),
                    env_steps_total=int(cells[7]),
                    train=SimpleNamespace(total_steps=epoch * steps_per_epoch),
                )
            )
        runs.append(SimpleNamespace(label=head[1], seed=int(head[2]), epochs=epochs))
    return runs


def earlier_rows(text: str) -> dict[str, dict[str, list[float] | list[int]]]:
    """Per label, the earlier report's per-seed values (seed order 0, 1, ...)."""
    rows: dict[str, dict[str, list[float] | list[int]]] = {}
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("| method | seeds |"))
    for line in lines[start + 2 :]:
        if not line.startswith("|"):
            break
        cells = [c.strip() for c in line.strip("|").split("|")]
        label, seeds = cells[0], int(cells[1])
        rows[label] = {
            **{f"{key}_se": _mean_se(cells[i])[1] * scale for key, i, scale in _SINGLE_SE},
            "reward": _values(cells[2], seeds),
            "failure_rate": [float(v) / 100 for v in cells[4].split(" / ")],
            "selected_failure_rate": [float(v) / 100 for v in cells[6].split(" / ")],
            "selected_epochs": [int(v) for v in cells[7].split(", ")],
            "selected_reward": _values(cells[8], seeds),
            "failure_auc": _values(cells[9], seeds, scale=0.01),
        }
    return rows


def kept_runs(root: Path) -> list[RunSummary]:
    """The kept run records, labelled by their directory name (``<label>-seed<k>``)."""
    runs = []
    for manifest in sorted(root.glob("*/manifest.json")):
        label = re.sub(r"-seed\d+$", "", manifest.parent.name)
        runs.append(RunStore(manifest.parent).summary().model_copy(update={"label": label}))
    return [r for r in runs if r.final_test is not None]


def pooled(earlier: dict[str, dict], runs: list[RunSummary]) -> list[MethodResult]:
    """One row per label over the earlier seeds and the kept runs' seeds, in seed order."""
    labels = list(dict.fromkeys([*earlier, *(r.label for r in runs)]))
    kept = {row.label: row for row in method_results(runs, labels)} if runs else {}
    rows = []
    for label in labels:
        old, new = earlier.get(label, {}), kept.get(label)
        n_old = len(old.get("failure_rate", []))
        seeds_new = sorted(r.seed for r in runs if r.label == label)
        if set(range(n_old)) & set(seeds_new):
            raise ValueError(f"{label}: seeds {seeds_new} overlap the earlier seeds 0..{n_old - 1}")
        seeds = n_old + len(seeds_new)

        def estimate(key: str, old: dict = old, new: MethodResult | None = new) -> SeedEstimate:
            values = old.get(key, []) + (getattr(new, key).per_seed if new else [])
            single = old.get(f"{key}_se", 0.0) if new is None else getattr(new, key).stderr
            return seed_estimate(values, single)

        rows.append(
            MethodResult(
                label=label,
                method=new.method if new else label,
                seeds=seeds,
                run_ids=new.run_ids if new else [],
                test_scenarios=1000,
                reward=estimate("reward"),
                failure_rate=estimate("failure_rate"),
                selected_reward=estimate("selected_reward"),
                selected_failure_rate=estimate("selected_failure_rate"),
                selected_epochs=old.get("selected_epochs", [])
                + (new.selected_epochs if new else []),
                failure_auc=estimate("failure_auc"),
                mean_genetic_distance=0.0,
                curriculum_genetic_distance=0.0,
                env_steps=0.0,
                stderr_over="seeds" if seeds > 1 else "test set",
            )
        )
    return rows


def effect(rows: list[MethodResult], method: str, baseline: str) -> str:
    """The paper's claim for one pair: failure rate at most half, s.e. intervals apart, reward
    not lower."""
    by = {r.label: r for r in rows}
    a, b = by[method], by[baseline]
    fa, fb = a.failure_rate, b.failure_rate
    apart = "yes" if fa.mean + fa.stderr < fb.mean - fb.stderr else "no"
    if min(a.seeds, b.seeds) < 2:
        apart = "— (a one-seed row has only its test-set s.e.)"
    ratio = fa.mean / fb.mean if fb.mean else float("nan")
    return (
        f"{method} vs {baseline} ({a.seeds} and {b.seeds} seeds): final failure rate "
        f"{100 * fa.mean:.1f} % vs {100 * fb.mean:.1f} % (ratio {ratio:.2f}; at most half: "
        f"{'yes' if ratio <= 0.5 else 'no'}); s.e. intervals apart: {apart}; "
        f"reward {a.reward.mean:.1f} vs {b.reward.mean:.1f} "
        f"(not lower: {'yes' if a.reward.mean >= b.reward.mean else 'no'})"
    )


def runs_markdown(curves: list, rows: list[MethodResult]) -> str:
    """Per run of the curve rows: when it started landing (first epoch under 50 % test
    failures) and, for kept runs, how its final policy failed on the 1000 test scenarios."""
    final = {(r.label, i): v for r in rows for i, v in enumerate(r.failure_rate.per_seed)}
    lines = [
        "| row | seed | first epoch < 50 % failures | final failure (%) "
        "| final failures: crashed / timeout (hovering) / out of bounds |",
        "|---|---:|---:|---:|---|",
    ]
    for label in CURVE_ROWS:
        seeds = sorted(r.seed for r in curves if r.label == label)
        for run in sorted((r for r in curves if r.label == label), key=lambda r: r.seed):
            rates = [e.evaluation.failure_rate for e in run.epochs]
            first = next((i + 1 for i, f in enumerate(rates) if f < 0.5), None)
            outcomes = "—"
            if getattr(run, "final_test", None) is not None:
                o = run.final_test.final.outcomes
                outcomes = " / ".join(
                    str(o.get(k, 0)) for k in ("crashed", "timeout", "out_of_bounds")
                )
            lines.append(
                f"| {label} | {run.seed} | {first or 'never'} "
                f"| {100 * final[(label, seeds.index(run.seed))]:.1f} | {outcomes} |"
            )
    return "\n".join(lines) + "\n"


def _check_recovery(earlier: dict[str, dict], text: str) -> None:
    """The earlier seeds alone, pooled, must print the earlier table line for line."""
    table = results_markdown(pooled(earlier, []), "lunar-lander").splitlines()[2:]
    lines = text.splitlines()
    start = lines.index(table[0])
    if lines[start : start + len(table)] != table:
        raise SystemExit("the earlier report's table is not recovered exactly from its values")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--earlier", default="ebdb96d", help="git revision of the earlier report")
    args = parser.parse_args()
    report = _earlier_report(args.earlier)
    earlier = earlier_rows(report)
    _check_recovery(earlier, report)
    runs = kept_runs(HERE / "runs")
    rows = pooled(earlier, runs)
    curves = [*earlier_curves(report), *runs]
    title = "lunar-lander: the issue's rows over all their seeds"
    comparison_curves(curves, CURVE_ROWS, HERE / "pooled-curves.png", title)
    lines = [
        "# LunarLander evidence, all seeds pooled\n",
        f"Written by `python docs/results/lunar-lander-evidence/pool_seeds.py --earlier "
        f"{args.earlier}`: seeds 0-1 (random-failure, gc-shuffled, gc-mix, gc-seeded, "
        "gc-latest: seed 0) from the report at that revision, later seeds from `runs/`.\n",
        results_markdown(rows, "lunar-lander"),
        *(f"- {effect(rows, m, 'base')}" for m in ("gc-generation", "random-failure")),
        "",
        "## Each run of those rows\n",
        runs_markdown(curves, rows),
        "![test failure rate per epoch (200 scenarios), mean ± s.e. over seeds](pooled-curves.png)",
    ]
    text = "\n".join(lines) + "\n"
    (HERE / "pooled.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
