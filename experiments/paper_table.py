"""The paper-shaped table: one row per method, one column per benchmark, our failure rate
beside the paper's, every cell of ours rebuilt from an experiment folder's committed records.

A table spec (`schemas.paper_table.TableSpec`, docs/results/table.toml) names, per cell, the
experiment folder (its ``spec.toml`` and kept records, `experiments.store.ExperimentStore`)
and the row of its comparison that fills it. A cell's figures are over the row's finished
runs (their final test); a row whose runs are still training, or a cell no experiment fills,
says so. Beneath the table, each filled cell in full: budget, seeds, the last epoch's and the
validation-selected policy's failure rate and reward with their 95 % t-intervals over seeds,
the paper's figures, and the folder the numbers come from.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

from experiments.comparison import method_results
from experiments.grid import Tabulation, spec_tabulation
from experiments.records import RecordError
from experiments.seed_comparison import RATE, seed_interval
from experiments.store import ExperimentStore
from gc_lib.results.run_store import RunDirError
from schemas.config import CompareConfig
from schemas.paper_table import PaperCell, PaperFigure, TableCell, TableSpec
from schemas.results import MethodResult, SeedInterval

BENCHMARK_NAMES = {
    "lunar-lander": "LunarLander",
    "bipedal-walker-hardcore": "BipedalWalker Hardcore",
    "bipedal-walker-system": "BipedalWalker System",
    "hopper": "Hopper",
    "walker": "Walker",
}


def read_table_spec(path: Path) -> TableSpec:
    """The table spec of a TOML file; `RecordError` (one line) for one that cannot be read
    or is not a table spec."""
    try:
        return TableSpec.model_validate(tomllib.loads(path.read_text()))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as error:
        raise RecordError(f"table: {path} cannot be read ({error})") from None
    except ValueError as error:  # pydantic's ValidationError is one
        first = str(error).splitlines()
        raise RecordError(f"table: {path}: {' '.join(first[1:3]).strip()}") from None


@dataclass(frozen=True)
class FilledCell:
    """A cell of ours: where it comes from and what its records say."""

    cell: TableCell
    benchmark: str
    spec: CompareConfig
    result: MethodResult | None
    """Over the row's finished runs (None: none has finished)."""
    planned: int
    """Seeds the spec plans for the row."""
    running: int
    """Of those, runs with epochs but no final test yet."""

    @property
    def budget(self) -> str:
        overrides = self.spec.overrides
        epochs, steps = overrides.get("epochs"), overrides.get("steps_per_epoch")
        if epochs is None or steps is None:
            return f"{self.spec.preset} preset"
        return f"{epochs} × {int(steps):,}".replace(",", " ")


def _tabulation(results: Path, experiment: str) -> Tabulation:
    """An experiment folder's spec and records, pooled (every run, finished or not)."""
    store = ExperimentStore(results / experiment)
    if not store.spec_path.is_file():
        raise RecordError(f"cells: {store.root} has no {store.spec_path.name}")
    try:
        return spec_tabulation(store.spec_path, store.records.root, partial=True, unfinished=True)
    except RunDirError as error:
        raise RecordError(f"cells: {experiment}: {error}") from None


def fill(cell: TableCell, results: Path, pooled: dict[str, Tabulation] | None = None) -> FilledCell:
    """One cell from the records of ``results/<cell.experiment>`` (``pooled``: the folders
    pooled so far, by name, so that cells of one experiment read its records once)."""
    pooled = {} if pooled is None else pooled
    if cell.experiment not in pooled:
        pooled[cell.experiment] = _tabulation(results, cell.experiment)
    table = pooled[cell.experiment]
    assert table.spec is not None and table.finished is not None
    labels = [row.label for row in table.spec.rows()]
    if cell.label not in labels:
        raise RecordError(
            f"cells: {cell.experiment} has no row {cell.label!r} (rows: {', '.join(labels)})"
        )
    finished = [r for r in table.finished if r.label == cell.label]
    running = [r for r in table.runs if r.label == cell.label and r not in finished]
    row = next(r for r in table.spec.rows() if r.label == cell.label)
    result = method_results(finished, [cell.label])[0] if finished else None
    return FilledCell(
        cell=cell,
        benchmark=table.spec.benchmark,
        spec=table.spec,
        result=result,
        planned=len(table.spec.seeds_of(row)),
        running=len(running),
    )


def _percent(interval: SeedInterval) -> str:
    if interval.ci_low is None or interval.ci_high is None:
        return f"{100 * interval.mean:.2f}"
    return f"{100 * interval.mean:.2f} [{100 * interval.ci_low:.2f}, {100 * interval.ci_high:.2f}]"


def _reward(interval: SeedInterval) -> str:
    if interval.ci_low is None or interval.ci_high is None:
        return f"{interval.mean:.1f}"
    return f"{interval.mean:.1f} [{interval.ci_low:.1f}, {interval.ci_high:.1f}]"


def _figure(figure: PaperFigure | None) -> str:
    if figure is None:
        return "—"
    if figure.stderr is None:
        return f"{figure.mean:.2f}"
    return f"{figure.mean:.2f} ± {figure.stderr:.2f}"


def _paper(paper: PaperCell | None) -> str:
    return _figure(None if paper is None else paper.failure_rate)


def _ours(filled: FilledCell | None) -> str:
    if filled is None:
        return "not run"
    if filled.result is None:
        return f"in progress ({filled.running} of {filled.planned} runs begun)"
    r = filled.result.failure_rate
    shown = f"**{100 * r.mean:.2f} ± {100 * r.stderr:.2f}** ({filled.result.seeds})"
    if filled.result.seeds < filled.planned:
        shown += f" of {filled.planned}"
    return shown


def build(
    spec: TableSpec, results: Path, links: Path = Path()
) -> tuple[dict[tuple[str, str], FilledCell], str]:
    """The filled cells by (method, benchmark), and the table with its details in Markdown,
    linking each cell's report as ``links/<experiment>/results.md`` (``links``: where the
    experiment folders are seen from the page the table goes in)."""
    filled: dict[tuple[str, str], FilledCell] = {}
    pooled: dict[str, Tabulation] = {}
    for cell in spec.cells:
        done = fill(cell, results, pooled)
        if done.benchmark not in spec.benchmarks:
            raise RecordError(f"cells: {cell.experiment} is on {done.benchmark}, not a column")
        key = (cell.method, done.benchmark)
        if key in filled:
            raise RecordError(f"cells: {cell.method} on {done.benchmark} is filled twice")
        filled[key] = done
    names = [BENCHMARK_NAMES.get(b, b) for b in spec.benchmarks]
    lines = [
        "Failure rate (%) of held-out test scenarios, the last epoch's policy: **ours** ± "
        "standard error over seeds (seeds; with one seed, over its test set), then the "
        "paper's ± its standard error (10 seeds, 3 on the BipedalWalkers). Budgets, intervals "
        "and rewards below.",
        "",
        "| method | " + " | ".join(f"{n} (ours) | {n} (paper)" for n in names) + " |",
        "|---|" + "---:|---:|" * len(names),
    ]
    for method in spec.methods:
        cells = []
        for benchmark in spec.benchmarks:
            paper = spec.paper.get(method, {}).get(benchmark)
            cells += [_ours(filled.get((method, benchmark))), _paper(paper)]
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "| method | benchmark | budget (epochs × steps) | seeds | last epoch: failure (%) "
        "[95 % CI] | reward [95 % CI] | selected: failure (%) [95 % CI] | reward [95 % CI] "
        "| paper: failure (%) | reward | records |",
        "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for method in spec.methods:
        for benchmark in spec.benchmarks:
            done = filled.get((method, benchmark))
            if done is None:
                continue
            paper = spec.paper.get(method, {}).get(benchmark)
            paper_reward = _figure(None if paper is None else paper.reward)
            report = ExperimentStore(links / done.cell.experiment).results_path
            where = f"[{done.cell.experiment}]({report.as_posix()})"
            note = f" ({done.cell.note})" if done.cell.note else ""
            if done.result is None:
                figures = ["—"] * 4
                seeds = f"0 of {done.planned}"
            else:
                r = done.result
                figures = [
                    _percent(seed_interval(r.failure_rate.per_seed, RATE)),
                    _reward(seed_interval(r.reward.per_seed)),
                    _percent(seed_interval(r.selected_failure_rate.per_seed, RATE)),
                    _reward(seed_interval(r.selected_reward.per_seed)),
                ]
                seeds = f"{r.seeds} of {done.planned}" if r.seeds < done.planned else f"{r.seeds}"
            lines.append(
                f"| {method} | {BENCHMARK_NAMES.get(benchmark, benchmark)} | {done.budget}{note} "
                f"| {seeds} | " + " | ".join(figures) + f" | {_paper(paper)} | {paper_reward} "
                f"| {where} |"
            )
    return filled, "\n".join(lines) + "\n"
