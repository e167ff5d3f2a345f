"""``compare`` and ``report``: methods × seeds trained and tabulated, or finished runs tabulated;
``progress``, ``repeats``, ``failures`` and ``retest`` on their records."""

from __future__ import annotations

# The commands import what they run inside their bodies (see gcurriculum/__init__.py): --help
# and a refused input answer before torch, JAX, Prefect's engine or MLflow load.
import os
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from pydantic import ValidationError

from flows.console import err, out
from gcurriculum.support import (
    UsageError,
    check_output_dir,
    fail,
    interruptible,
    parse_overrides,
)
from schemas.presets import ConfigError, format_validation_error

if TYPE_CHECKING:
    from experiments.grid import FailureLists
    from schemas.results import CurriculumRetest

app = typer.Typer()


def _seed_list(text: str) -> list[int]:
    try:
        return sorted({int(part) for part in text.split(",") if part.strip()})
    except ValueError:
        raise UsageError(f"only_seeds: {text!r} is not a comma-separated list of seeds") from None


@app.command()
def compare(
    benchmark: Annotated[str | None, typer.Option(help="Default: lunar-lander.")] = None,
    methods: Annotated[
        str | None, typer.Option(help="Comma-separated, e.g. gc,base,random-failure.")
    ] = None,
    seeds: Annotated[int | None, typer.Option(help="Seeds 0..N-1 per method.")] = None,
    preset: Annotated[str | None, typer.Option(help="Default: demo.")] = None,
    spec_file: Annotated[
        Path | None,
        typer.Option(
            "--spec",
            help="TOML file with the comparison (benchmark, preset, seeds, methods, variants "
            "with their own overrides and seeds, overrides); the options above override it.",
        ),
    ] = None,
    set_: Annotated[
        list[str] | None, typer.Option("--set", help="KEY=VALUE override for every run.")
    ] = None,
    directory: Annotated[
        Path | None, typer.Option("--dir", help="Comparison directory; an existing one resumes.")
    ] = None,
    workers: Annotated[
        int,
        typer.Option(
            min=1,
            help="Runs at a time: worker processes of a local Dask cluster (default: one per "
            "core); 1 trains them one after the other.",
        ),
    ] = os.cpu_count() or 1,
    address: Annotated[
        str | None, typer.Option(help="Run on an existing Dask scheduler, e.g. tcp://host:8786.")
    ] = None,
    only_seeds: Annotated[
        str | None,
        typer.Option(
            help="Comma-separated seeds, e.g. 1,2: train and tabulate only their runs (the "
            "rest of the grid trained elsewhere or later; `report --spec` pools the records)."
        ),
    ] = None,
) -> None:
    """Train methods (or variants) × seeds with one preset; print and log the paper's tables.

    Runs go to a local Dask cluster, one single-threaded worker per core (or --address);
    several processes can also share one --dir: each trains the runs no other holds.
    """
    try:
        from experiments.design import comparison_spec, read_spec, run_configs
        from flows.cluster import check_cluster

        spec = comparison_spec(
            read_spec(spec_file) if spec_file is not None else None,
            benchmark=benchmark,
            methods=[m.strip() for m in methods.split(",") if m.strip()] if methods else None,
            seeds=seeds,
            preset=preset,
            overrides=parse_overrides(set_ or []),
        )
        chosen = _seed_list(only_seeds) if only_seeds is not None else None
        configs = run_configs(spec, chosen)
        check_cluster(address)
        if directory is not None:
            check_output_dir("dir", directory)
    except ValidationError as error:
        raise fail(format_validation_error(error)) from None
    except (ConfigError, UsageError) as error:
        raise fail(str(error)) from None
    from flows.compare import compare_methods, default_compare_dir

    err.print(
        f"comparing {len(configs)} runs: {', '.join(spec.labels())}, {spec.preset} preset",
        highlight=False,
    )
    where = str(directory) if directory else default_compare_dir(spec)
    again = f"compare {'--spec ' + str(spec_file) if spec_file else '...'} --dir {where}"
    if chosen is not None:
        again += f" --only-seeds {','.join(map(str, chosen))}"
    progress = f"progress --records {where}" + (f" --spec {spec_file}" if spec_file else "")
    kept = f"finished runs and committed epochs are kept in {where}"
    with interruptible(kept, again, progress):
        summary = compare_methods(spec, where, workers, address, chosen)
    from experiments.comparison import ablation_markdown, results_markdown

    out.print(results_markdown(summary.rows, summary.benchmark), highlight=False)
    out.print(ablation_markdown(summary.rows), highlight=False)
    out.print(f"comparison MLflow run id {summary.mlflow_run_id}", highlight=False)
    for failure in summary.failed:
        err.print(f"run {failure.run_dir} failed: {failure.error}", highlight=False)
    if summary.failed:
        raise typer.Exit(code=1)


@app.command()
def report(
    run_dirs: Annotated[
        list[Path] | None, typer.Argument(help="Run directories to tabulate together.")
    ] = None,
    out_dir: Annotated[
        Path, typer.Option("--out", help="Directory for results.md and curves.png.")
    ] = Path("report"),
    labels: Annotated[
        str | None,
        typer.Option(
            help="Comma-separated row name per run dir (runs sharing one are pooled as seeds); "
            "default: each run's method."
        ),
    ] = None,
    spec_file: Annotated[
        Path | None,
        typer.Option(
            "--spec",
            help="Tabulate the runs this comparison spec describes, from --records: every "
            "record must be one of its runs, with its config; two of one row and seed, or a "
            "run without a record, are refused (unless --partial).",
        ),
    ] = None,
    records: Annotated[
        Path | None, typer.Option(help="--spec: the folder of run records (or run dirs).")
    ] = None,
    partial: Annotated[
        bool,
        typer.Option(
            help="--spec: tabulate the runs there are even if some are missing or unfinished "
            "(the tables name those left out)."
        ),
    ] = False,
    unfinished: Annotated[
        bool,
        typer.Option(
            help="--spec: tabulate unfinished runs too, with the epochs they have (the tables "
            "say which, and that their final and selected policies are scored on the per-epoch "
            "test set)."
        ),
    ] = False,
    keep: Annotated[
        Path | None,
        typer.Option(
            help="--spec: copy the pooled runs' records (manifest, tables) here; a record "
            "there further along than its run stays as it is."
        ),
    ] = None,
    curricula: Annotated[bool, typer.Option(help="--keep: the curricula too.")] = False,
) -> None:
    """Tabulate finished or partial runs (no training): per-method table, each row's
    differences over seeds from the first row (or from the spec's compared_with; paired
    differences for a spec with starts), curves, epochs."""
    from experiments.grid import listed_tabulation, spec_tabulation
    from experiments.records import RecordError, check_pooled
    from experiments.report import write_comparison
    from experiments.store import ExperimentStore
    from gc_lib.results.run_store import RunDirError

    try:
        check_output_dir("out", out_dir)  # before any record is read
        if keep is not None:
            check_output_dir("keep", keep)
        if spec_file is not None:
            table = spec_tabulation(spec_file, records, partial=partial, unfinished=unfinished)
            pairs, seed_pairs = table.spec.pairs(), table.spec.seed_pairs()
        else:
            table = listed_tabulation(run_dirs or [], labels)
            pairs, seed_pairs = [], []
        row_labels = check_pooled(table.runs)
        if spec_file is None:  # listed runs: every row against the first, over seeds
            seed_pairs = [(label, row_labels[0]) for label in row_labels[1:]]
    except (RecordError, RunDirError, UsageError, ConfigError) as error:
        raise fail(str(error)) from None
    except ValidationError as error:
        raise fail(f"spec: {format_validation_error(error)}") from None
    for gap in table.left_out:
        err.print(f"left out: {gap}", highlight=False)
    files = write_comparison(
        table.runs,
        row_labels,
        out_dir,
        table.title,
        per_run_tables=True,
        pairs=pairs,
        seed_pairs=seed_pairs,
        note=table.note,
        seed_runs=table.finished,
    )
    if keep is not None:
        for name in ExperimentStore(keep).keep(table.runs, curricula=curricula):
            err.print(f"--keep: {name} left as it was: its run is behind it", highlight=False)
    out.print(files.results_md, highlight=False)
    written = [files.results, files.curves, *([files.tsne] if files.tsne else [])]
    out.print(f"wrote {', '.join(map(str, written))}", highlight=False)


@app.command()
def progress(
    records: Annotated[
        Path, typer.Option(help="A comparison directory (or a folder of run records).")
    ],
    spec_file: Annotated[
        Path | None,
        typer.Option(
            "--spec",
            help="The comparison spec (TOML) the grid was started with: its runs without a "
            "record are listed too (without it, the runs of the records there).",
        ),
    ] = None,
    workers: Annotated[
        int, typer.Option(min=1, help="Runs at a time, for the wall time left.")
    ] = os.cpu_count() or 1,
) -> None:
    """How far a comparison is: each run's epochs, pace and time left, and the grid's wall
    time left on --workers (from the records' timings; nothing is trained)."""
    from experiments.grid import pooled_records, pooled_spec
    from experiments.progress import grid_progress, progress_markdown
    from experiments.records import RecordError
    from gc_lib.results.run_store import RunDirError

    try:
        if spec_file is not None:
            _, pooled = pooled_spec(spec_file, records)
        else:
            pooled = pooled_records(records)
    except (RecordError, RunDirError, UsageError, ConfigError) as error:
        raise fail(str(error)) from None
    except ValidationError as error:
        raise fail(f"spec: {format_validation_error(error)}") from None
    text = progress_markdown(grid_progress(pooled), workers)
    out.print(text, end="", highlight=False, markup=False, soft_wrap=True)


@app.command()
def repeats(
    run_dirs: Annotated[
        list[Path], typer.Argument(help="Run directories (or records) to check, e.g. restarts.")
    ],
    records: Annotated[
        Path,
        typer.Option(help="The folder of kept records, one per run, named as the run's folder."),
    ],
) -> None:
    """Whether each run repeats its kept record (records/<run dir name>): the same config and,
    epoch by epoch, the same outcomes to the last digit (timings aside), and the same final
    test where both have one. A run restarted on another CPU model is a new training of the
    config: this names where it first departs. Exit code 1 if any run departs."""
    from experiments.repetition import repetition, repetition_text
    from experiments.store import ExperimentStore
    from gc_lib.results.run_store import RunDirError, RunStore

    try:
        pairs = []
        for directory in run_dirs:
            kept = ExperimentStore(records).record(directory.name)
            if kept is None:
                raise UsageError(f"records: no record of {directory.name} in {records}")
            pairs.append((kept.read_manifest(), RunStore(directory).read_manifest()))
    except (RunDirError, UsageError) as error:
        raise fail(str(error)) from None
    results = [repetition(record, run) for record, run in pairs]
    for directory, result in zip(run_dirs, results, strict=True):
        out.print(repetition_text(str(directory), result), highlight=False, soft_wrap=True)
    if not all(r.repeats for r in results):
        raise typer.Exit(code=1)


@app.command()
def table(
    spec_file: Annotated[
        Path,
        typer.Option(
            "--spec",
            help="The table spec (TOML): rows, columns, the cells our experiment folders fill "
            "and the paper's figures.",
        ),
    ] = Path("docs/results/table.toml"),
    results: Annotated[
        Path | None,
        typer.Option(help="The folder of experiment folders (default: the spec's folder)."),
    ] = None,
    links: Annotated[
        Path,
        typer.Option(
            help="Where the experiment folders are seen from the page the table goes in (its "
            "links to each cell's report)."
        ),
    ] = Path(),
) -> None:
    """The paper-shaped table: per method and benchmark our failure rate beside the paper's,
    each cell of ours from an experiment folder's committed records; beneath it each cell's
    budget, seeds, intervals and rewards."""
    from experiments.paper_table import build, read_table_spec
    from experiments.records import RecordError

    try:
        spec = read_table_spec(spec_file)
        _, text = build(spec, results if results is not None else spec_file.parent, links)
    except (RecordError, ConfigError) as error:
        raise fail(str(error)) from None
    except ValidationError as error:
        raise fail(f"cells: {format_validation_error(error)}") from None
    out.print(text, end="", highlight=False, markup=False, soft_wrap=True)


FromEpoch = Annotated[
    int,
    typer.Option(
        "--from-epoch",
        min=1,
        help="Leave out the epochs before this one (a run's early, unconverged policies).",
    ),
]


@app.command()
def failures(
    run_dirs: Annotated[
        list[Path], typer.Argument(help="Run directories or records, scored on one test set.")
    ],
    from_epoch: FromEpoch = 1,
) -> None:
    """Which test scenarios the runs' policies fail: the floor, whether failures persist into
    the next epoch or are shared across runs, and how the GA's bred scenarios fail."""
    from experiments.failure_overlap import overlap_markdown

    found = _failure_lists(run_dirs, from_epoch)
    if from_epoch > 1:
        out.print(f"Epochs {from_epoch} on.\n", highlight=False)
    since = [r.since(from_epoch) for r in found.runs]
    text = overlap_markdown(since, _describer(found.run_dirs[0]))
    out.print(text, end="", highlight=False, markup=False, soft_wrap=True)


def _describer(run_dir: Path) -> Callable[[int], str] | None:
    """What test scenario *i* of a run (or record) is, in words; None without its test set
    (the runs share one: each run's test set is the benchmark's first scenarios)."""
    from gc_lib.results.run_store import RunStore
    from gc_lib.rl.scenarios import ScenarioSampler

    store = RunStore(run_dir)
    if not store.test_set_path.exists():
        return None
    test_set = store.read_test_set()
    sampler = ScenarioSampler(store.read_manifest().config.benchmark)

    def describe(index: int) -> str:
        return sampler.describe(test_set[index])

    return describe


@app.command()
def retest(
    run_dirs: Annotated[
        list[Path],
        typer.Argument(
            help="Run directories of gc or its variants (they hold the policies), or records "
            "of runs retested before; runs of other methods are left out."
        ),
    ],
    from_epoch: FromEpoch = 1,
) -> None:
    """Does training on a curriculum fix its scenarios? Each epoch's curriculum replayed by
    the frozen policy it was searched against and by the policy trained on it; writes
    epochs/NNNN/curriculum_retest.json in each run directory and prints the table."""
    from experiments.grid import retest_rows
    from experiments.retest import retest_markdown
    from gc_lib.results.curriculum_retest import replays_curricula, retest_run
    from gc_lib.results.run_store import RunDirError

    found = _failure_lists(run_dirs, from_epoch)
    pairs = [(d, r.since(from_epoch - 1)) for d, r in zip(found.run_dirs, found.runs, strict=True)]
    for directory, run in pairs:  # each retested epoch and the one before
        if not replays_curricula(run.method):
            reason = f"a {run.method} run: no GA curricula"
            err.print(f"left out: {directory} ({reason})", highlight=False)
    pairs = [(d, r) for d, r in pairs if replays_curricula(r.method)]
    if not pairs:
        raise fail("run_dirs: none is a run of gc or its variants")
    retests = []
    for directory, _ in pairs:

        def done(retest: CurriculumRetest, name: str = directory.name) -> None:
            err.print(f"{name}: epoch {retest.epoch} retested", highlight=False)

        try:
            retests.append(retest_run(directory, from_epoch, done))
        except RunDirError as error:
            raise fail(f"run_dirs: {str(error).removeprefix('run_dir: ')}") from None
    rows = retest_rows([r for _, r in pairs], retests)
    if from_epoch > 1:
        out.print(f"Epochs {from_epoch} on.\n", highlight=False)
    out.print(retest_markdown(rows), end="", highlight=False, markup=False, soft_wrap=True)


def _failure_lists(run_dirs: list[Path], from_epoch: int) -> FailureLists:
    """`experiments.grid.failure_lists`, the runs left out said on stderr, a bad input one
    line and exit code 2."""
    from experiments.grid import failure_lists
    from experiments.records import RecordError

    try:
        found = failure_lists(run_dirs, from_epoch)
    except RecordError as error:
        raise fail(str(error)) from None
    for gap in found.left_out:
        err.print(f"left out: {gap}", highlight=False)
    return found
