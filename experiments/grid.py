"""A comparison's runs gathered for its tables: a spec's grid matched to the records of a
comparison directory, or run directories listed by hand, and the test-failure lists of runs
scored on one test set. The CLI's ``report``, ``progress``, ``failures`` and ``retest`` are
thin wrappers over these; each refuses bad input with `RecordError` (one line, naming the
option: ``records``, ``run_dirs``, ``labels``, ``from_epoch``)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from experiments.design import comparison_spec, read_spec, run_configs
from experiments.failure_overlap import RunFailures, floor, persistence, run_failures
from experiments.records import PooledRecords, RecordError, pool_records
from experiments.retest import RetestRow
from experiments.store import ExperimentStore
from gc_lib.results.run_store import RunDirError, RunStore
from schemas.config import CompareConfig
from schemas.results import CurriculumRetest, RunSummary


def pooled_spec(spec_file: Path, records: Path | None) -> tuple[CompareConfig, PooledRecords]:
    """The spec of ``spec_file`` and its runs' records in the comparison directory ``records``
    (`experiments.records.pool_records`)."""
    if records is None:
        raise RecordError("records: --spec needs --records (the folder of run records)")
    if not records.is_dir():
        raise RecordError(f"records: {records} is not a directory")
    spec = comparison_spec(read_spec(spec_file))
    expected = {(c.name, c.seed): c for c in run_configs(spec)}
    return spec, ExperimentStore(records).pool(expected)


def pooled_records(records: Path) -> PooledRecords:
    """The records of a comparison directory, without a spec: the runs its records are."""
    if not records.is_dir():
        raise RecordError(f"records: {records} is not a directory")
    found = ExperimentStore(records).record_dirs()
    if not found:
        manifest = RunStore(records).manifest_path.name
        raise RecordError(f"records: no run record ({manifest}) in {records}")
    try:
        configs = [RunStore(d).read_manifest().config for d in found]
    except RunDirError as error:
        raise RecordError(f"records: {error}") from None
    return pool_records({(c.name, c.seed): c for c in configs}, found)


@dataclass
class Tabulation:
    """The runs one report tabulates, and what its tables say of them."""

    runs: list[RunSummary]
    title: str
    finished: list[RunSummary] | None = None
    """The finished runs among them (None: listed runs, all taken as they are)."""
    spec: CompareConfig | None = None
    note: str = ""
    """What the tables leave out, for a reader."""
    left_out: list[str] = field(default_factory=list)
    """The spec's runs the tables leave out, each with why."""


def spec_tabulation(
    spec_file: Path, records: Path | None, *, partial: bool, unfinished: bool
) -> Tabulation:
    """The spec's runs to tabulate from its records, checked; `RecordError` for runs of the
    spec missing unless ``partial``, which tabulates what there is."""
    spec, pooled = pooled_spec(spec_file, records)
    gaps = pooled.gaps(unfinished=unfinished)
    if gaps and not partial:
        raise RecordError(f"records: {len(gaps)} run(s) of the spec missing: {', '.join(gaps)}")
    return Tabulation(
        runs=pooled.tabulated(unfinished=unfinished),
        title=f"{spec.benchmark} · {spec.preset} preset · {spec_file.parent.name}",
        finished=pooled.tabulated(unfinished=False),
        spec=spec,
        note=pooled.gaps_note(unfinished=unfinished),
        left_out=gaps,
    )


def listed_tabulation(run_dirs: Sequence[Path], labels: str | None) -> Tabulation:
    """The runs given by hand (each labelled by ``labels``, comma-separated, else by its
    method) that have a committed epoch, and the tables' title."""
    names = [x.strip() for x in labels.split(",")] if labels is not None else None
    if names is not None and (len(names) != len(run_dirs) or not all(names)):
        raise RecordError(f"labels: {len(names)} label(s) for {len(run_dirs)} run directories")
    try:
        runs = [RunStore(d).summary() for d in run_dirs]
    except RunDirError as error:
        raise RecordError(str(error).replace("run_dir:", "run_dirs:", 1)) from None
    if names is not None:
        runs = [r.model_copy(update={"label": n}) for r, n in zip(runs, names, strict=True)]
    runs = [r for r in runs if r.epochs]
    title = (
        f"{runs[0].benchmark}: {', '.join(dict.fromkeys(r.label for r in runs))}" if runs else ""
    )
    return Tabulation(runs=runs, title=title)


@dataclass
class FailureLists:
    """Runs' test-failure lists, all on one test set, and the runs left out with why."""

    run_dirs: list[Path]
    runs: list[RunFailures]
    left_out: list[str] = field(default_factory=list)


def failure_lists(run_dirs: Sequence[Path], from_epoch: int) -> FailureLists:
    """The runs' test-failure lists (`failure_overlap.run_failures`); a run without an epoch
    from ``from_epoch`` on is left out; `RecordError` if that leaves none, a run cannot be
    read, or the runs were scored on test sets of different sizes."""
    try:
        runs = [run_failures(directory) for directory in run_dirs]
    except RunDirError as error:
        raise RecordError(f"run_dirs: {str(error).removeprefix('run_dir: ')}") from None
    kept = [i for i, run in enumerate(runs) if max(run.by_epoch, default=0) >= from_epoch]
    left_out = [
        f"{run_dirs[i]} (no epoch from {from_epoch} on)"
        for i in sorted(set(range(len(runs))) - set(kept))
    ]
    if not kept:
        raise RecordError(f"from_epoch: none of the runs has an epoch from {from_epoch} on")
    dirs, runs = [run_dirs[i] for i in kept], [runs[i] for i in kept]
    if len({r.scenarios for r in runs}) > 1:
        sizes = ", ".join(f"{d}: {r.scenarios}" for d, r in zip(dirs, runs, strict=True))
        raise RecordError(f"run_dirs: scored on test sets of different sizes ({sizes})")
    return FailureLists(dirs, runs, left_out)


def retest_rows(
    runs: Sequence[RunFailures], retests: Sequence[Sequence[CurriculumRetest]]
) -> list[RetestRow]:
    """One row per label (in order of appearance) of the runs' curriculum retests, beside the
    persistence of their held-out test failures without the runs' common floor."""
    low = floor(runs)
    rows = []
    for label in dict.fromkeys(r.label for r in runs):
        mine = [i for i, r in enumerate(runs) if r.label == label]
        held = persistence([runs[i] for i in mine], low)
        rows.append(RetestRow(label, [t for i in mine for t in retests[i]], held))
    return rows
