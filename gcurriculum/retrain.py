"""``gcurriculum retrain | promote | rollback | lineage | archive``: re-training with a gate.

``retrain`` runs the retrain flow once (what a scheduled run does). ``promote`` and
``rollback`` move the ``champion`` alias by hand (with a ``--reason``, recorded), after showing
the evaluation the gate would make. ``lineage`` prints a version's ancestry. ``archive show |
export | add`` let a person look at and feed the failure archive.
"""

from __future__ import annotations

# The commands import what they run inside their bodies (see gcurriculum/__init__.py): --help
# and a refused input answer before torch, JAX, Prefect's engine or MLflow load.
from pathlib import Path
from typing import Annotated

import typer
from pydantic import ValidationError

from flows.console import out
from gc_lib.methods.registry import configure
from gcurriculum.support import (
    UsageError,
    check_choice,
    check_output_file,
    fail,
    interruptible,
    parse_overrides,
)
from schemas.benchmark import BENCHMARK_IDS
from schemas.presets import ConfigError, format_validation_error

Benchmark = Annotated[str, typer.Option(help=f"One of: {', '.join(BENCHMARK_IDS)}.")]
Method = Annotated[str, typer.Option(help="Method whose registered model is re-trained.")]


def _show(decision: object) -> None:
    from rich.markdown import Markdown

    out.print(Markdown(decision.markdown()))  # type: ignore[attr-defined]


app = typer.Typer()
archive_app = typer.Typer(help="Look at a benchmark's failure archive.", no_args_is_help=True)
app.add_typer(archive_app, name="archive")


@app.command()
def retrain(
    benchmark: Benchmark = "lunar-lander",
    method: Method = "gc",
    preset: Annotated[str, typer.Option()] = "demo",
    epochs: Annotated[int, typer.Option(help="K: epochs on top of the champion.")] = 2,
    alpha: Annotated[
        float, typer.Option(help="Held-out test: McNemar significance level (fails less).")
    ] = 0.05,
    archive_alpha: Annotated[
        float, typer.Option(help="Failure archive: significance of the not-worse test.")
    ] = 0.05,
    archive_margin: Annotated[
        float, typer.Option(help="Failure archive: how much worse is still not worse (0.05).")
    ] = 0.05,
    archive_min_size: Annotated[
        int, typer.Option(help="Failure archive: fewer scenarios only warn, never veto.")
    ] = 100,
    reward_margin: Annotated[
        float, typer.Option(help="Allowed reward loss, fraction of the champion's reward.")
    ] = 0.05,
    gate_size: Annotated[
        int, typer.Option(min=1, help="Fresh held-out scenarios the gate plays.")
    ] = 1000,
    detectable_drop: Annotated[
        float | None,
        typer.Option(help="Size the gate to detect this drop in failure rate (80 % power)."),
    ] = None,
    set_: Annotated[list[str] | None, typer.Option("--set", help="KEY=VALUE override.")] = None,
) -> None:
    """Re-train once: warm-start from the champion, train K epochs, gate, maybe promote."""
    from schemas.promotion import GateConfig, RetrainConfig

    try:
        request = RetrainConfig(
            benchmark=benchmark,  # type: ignore[arg-type]
            method=method,
            preset=preset,
            epochs=epochs,
            overrides=parse_overrides(set_ or []),
            gate=GateConfig(
                alpha=alpha,
                archive_alpha=archive_alpha,
                archive_margin=archive_margin,
                archive_min_size=archive_min_size,
                reward_margin=reward_margin,
                test_size=gate_size,
                detectable_drop=detectable_drop,
            ),
        )
        configure(benchmark, preset, method=method, overrides=request.overrides)
    except ValidationError as error:
        raise fail(format_validation_error(error)) from None
    except (ConfigError, UsageError) as error:
        raise fail(str(error)) from None
    from flows.retrain import retrain as retrain_flow
    from tasks.retrain import NoChampion, check_retrainable

    try:
        check_retrainable(request)
    except NoChampion as error:
        raise fail(str(error)) from None
    with interruptible("committed epochs are kept in the challenger's run", "retrain ..."):
        result = retrain_flow(request)
    _show(result.decision)
    if result.bootstrapped:
        out.print(f"{result.champion_before} was made the first champion (bootstrap)")
    out.print(f"champion now {result.champion_after}", highlight=False)
    out.print(
        f"failure archive version {result.archive_version} (the gate played "
        f"version {result.archive_version_used})",
        highlight=False,
    )


Reason = Annotated[str, typer.Option(help="Why (recorded in the champion history).")]


def _move(benchmark: str, method: str, version: str | None, reason: str) -> None:
    """A hand move of ``champion`` (``version`` None: a rollback), after the evaluation."""
    from schemas.naming import registered_model_name
    from schemas.promotion import GateConfig
    from tasks import archive_store, registry
    from tasks.promotion import evaluate_gate, manual_target, move

    name = registered_model_name(benchmark, method)
    try:
        check_choice("benchmark", benchmark, BENCHMARK_IDS)
        if not reason.strip():
            raise UsageError("reason: say why the champion moves (--reason)")
        champion, target = manual_target(name, benchmark, version)
        archive = archive_store.load_archive(benchmark)
        decision = evaluate_gate(champion, target, GateConfig(), archive)
    except (UsageError, registry.RegistryError) as error:
        raise fail(str(error)) from None
    _show(decision)
    action = "rollback" if version is None else "manual-promote"
    if not move(name, target, champion.version, action, reason, decision):
        raise fail(f"champion: it moved while this ran; {champion.uri} is no longer the champion")
    out.print(f"champion now {target.uri} (was {champion.uri})", highlight=False)


@app.command()
def promote(
    version: Annotated[str, typer.Argument(help="Registered version to make the champion.")],
    reason: Reason,
    benchmark: Benchmark = "lunar-lander",
    method: Method = "gc",
) -> None:
    """Make a version the champion by hand, after showing the gate's evaluation of it."""
    _move(benchmark, method, version, reason)


@app.command()
def rollback(reason: Reason, benchmark: Benchmark = "lunar-lander", method: Method = "gc") -> None:
    """Give ``champion`` back to the champion before it in the champion history."""
    _move(benchmark, method, None, reason)


@app.command()
def lineage(
    model: Annotated[
        str,
        typer.Argument(
            help="MODEL@alias or MODEL/version, e.g. gcurriculum-lunar-lander-gc@champion."
        ),
    ],
) -> None:
    """The version's ancestry to the first ancestor: parent, run, git commit, config hash,
    gate."""
    from rich.table import Table

    from tasks import registry

    try:
        name, version = registry.resolve(model)
        chain = registry.lineage(name, version)
    except registry.RegistryError as error:
        raise fail(str(error)) from None
    table = Table("version", "parent", "run", "git commit", "config", "gate", "stream", "archive")
    for tags in chain:
        table.add_row(
            tags["version"],
            tags.get("parent", "?"),
            tags["run_id"][:12],
            tags.get("git_commit", "?")[:12],
            tags.get("config_hash", "?"),
            tags.get("gate", tags.get("bootstrapped", "—")[:9]),
            tags.get("gate_stream", "—"),
            tags.get("gate_archive_version", "—"),
        )
    out.print(table)


@archive_app.command("show")
def archive_show(
    benchmark: Benchmark = "lunar-lander",
    last: Annotated[int, typer.Option(help="Entries to list (newest).")] = 10,
) -> None:
    """Version, size and the newest entries of the failure archive."""
    from collections import Counter

    from rich.table import Table

    from tasks.archive_store import load_archive

    if benchmark not in BENCHMARK_IDS:
        raise fail(f"benchmark: unknown benchmark {benchmark!r}")
    if last < 0:
        raise fail(f"last: {last} entries; give 0 or more")
    archive = load_archive(benchmark)
    kinds = Counter(e.kind for e in archive.entries)
    out.print(
        f"{benchmark} failure archive: version {archive.version}, {len(archive.entries)} "
        f"scenarios (cap {archive.cap}; curriculum {kinds['curriculum']}, test "
        f"{kinds['test']})",
        highlight=False,
    )
    table = Table("index", "seed", "draws", "kind", "epoch", "source")
    start = max(0, len(archive.entries) - last)
    for index, entry in enumerate(archive.entries[start:], start=start):
        table.add_row(
            str(index),
            str(entry.scenario.seed),
            str(len(entry.scenario.genes)),
            entry.kind,
            str(entry.epoch),
            entry.source,
        )
    out.print(table)


@archive_app.command("export")
def archive_export(
    out_file: Annotated[Path, typer.Option("--out", help="A curriculum-format JSON file.")],
    benchmark: Benchmark = "lunar-lander",
) -> None:
    """Write the archive as a curriculum file: `gcurriculum replay FILE --index i` plays it."""
    from tasks.archive_store import load_archive

    if benchmark not in BENCHMARK_IDS:
        raise fail(f"benchmark: unknown benchmark {benchmark!r}")
    try:
        check_output_file("out", out_file)
    except UsageError as error:
        raise fail(str(error)) from None
    archive = load_archive(benchmark)
    if not archive.entries:
        raise fail(f"benchmark: the {benchmark} failure archive is empty")
    out_file.write_text(archive.as_curriculum().to_json())
    out.print(f"wrote {len(archive.entries)} scenarios to {out_file}", highlight=False)


@archive_app.command("add")
def archive_add(
    run_dirs: Annotated[list[Path], typer.Argument(help="Run directories to add.")],
) -> None:
    """Add the failures of finished or partial runs to their benchmark's archive."""
    from gc_lib.results.run_store import RunDirError, RunStore
    from tasks.archive_store import add_runs

    try:
        benchmarks = {RunStore(d).read_manifest().config.benchmark for d in run_dirs}
    except RunDirError as error:
        raise fail(str(error).replace("run_dir:", "run_dirs:", 1)) from None
    if len(benchmarks) != 1:
        raise fail(f"run_dirs: runs of several benchmarks ({', '.join(sorted(benchmarks))})")
    try:
        archive = add_runs(benchmarks.pop(), [str(d) for d in run_dirs])
    except RunDirError as error:  # a damaged record: nothing is added
        raise fail(str(error).replace("run_dir:", "run_dirs:", 1)) from None
    out.print(
        f"{archive.benchmark} failure archive: version {archive.version}, "
        f"{len(archive.entries)} scenarios",
        highlight=False,
    )
