"""``gcurriculum retrain | promote | rollback | archive``: re-training with a promotion gate.

``retrain`` runs the retrain flow once (what a scheduled run does). ``promote`` and
``rollback`` move the ``champion`` alias by hand, after showing the same paired evaluation the
gate would make. ``archive show | export`` let a person look at the failure archive.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from pydantic import ValidationError

from flows.cli.support import UsageError, fail, interruptible, parse_overrides
from flows.console import out
from gc_lib.methods.registry import configure
from schemas.benchmark import BENCHMARK_IDS
from schemas.presets import ConfigError, format_validation_error

Benchmark = Annotated[str, typer.Option(help=f"One of: {', '.join(BENCHMARK_IDS)}.")]
Method = Annotated[str, typer.Option(help="Method whose registered model is re-trained.")]


def _gate(alpha: float, reward_tolerance: float) -> object:
    from schemas.promotion import GateConfig

    return GateConfig(alpha=alpha, reward_tolerance=reward_tolerance)


def _show(decision: object, champion: str, challenger: str) -> None:
    from rich.markdown import Markdown

    out.print(Markdown(decision.markdown(champion, challenger)))  # type: ignore[attr-defined]


app = typer.Typer()
archive_app = typer.Typer(help="Look at a benchmark's failure archive.", no_args_is_help=True)
app.add_typer(archive_app, name="archive")


@app.command()
def retrain(
    benchmark: Benchmark = "lunar-lander",
    method: Method = "gc",
    preset: Annotated[str, typer.Option()] = "demo",
    epochs: Annotated[int, typer.Option(help="K: epochs on top of the champion.")] = 2,
    alpha: Annotated[float, typer.Option(help="Gate: McNemar significance level.")] = 0.05,
    reward_tolerance: Annotated[
        float, typer.Option(help="Gate: allowed reward loss, fraction of the champion's.")
    ] = 0.05,
    set_: Annotated[list[str] | None, typer.Option("--set", help="KEY=VALUE override.")] = None,
) -> None:
    """Re-train once: warm-start from the champion, train K epochs, gate, maybe promote."""
    from schemas.promotion import RetrainConfig

    try:
        request = RetrainConfig(
            benchmark=benchmark,  # type: ignore[arg-type]
            method=method,  # type: ignore[arg-type]
            preset=preset,
            epochs=epochs,
            overrides=parse_overrides(set_ or []),
            gate=_gate(alpha, reward_tolerance),  # type: ignore[arg-type]
        )
        configure(benchmark, preset, method=method, overrides=request.overrides)
    except ValidationError as error:
        raise fail(format_validation_error(error)) from None
    except (ConfigError, UsageError) as error:
        raise fail(str(error)) from None
    from flows.retrain import retrain as retrain_flow

    with interruptible("committed epochs are kept in the challenger's run", "retrain ..."):
        result = retrain_flow(request)
    if result.decision is not None:
        assert result.champion_before is not None
        _show(result.decision, result.champion_before, result.challenger)
    out.print(f"champion now {result.champion_after}", highlight=False)
    out.print(
        f"failure archive version {result.archive_version} (the gate played "
        f"version {result.archive_version_used})",
        highlight=False,
    )


def _move(benchmark: str, method: str, version: str | None, to_previous: bool) -> None:
    from schemas.naming import registered_model_name
    from tasks import archive_store, registry
    from tasks.promotion import evaluate_pair, paired_scenarios, record_decision

    name = registered_model_name(benchmark, method)
    try:
        if benchmark not in BENCHMARK_IDS:
            raise UsageError(f"benchmark: unknown benchmark {benchmark!r}")
        champion = registry.alias_version(name, registry.CHAMPION)
        if champion is None:
            raise UsageError(f"champion: model {name!r} has no champion yet")
        if to_previous:
            target = registry.alias_version(name, registry.PREVIOUS)
            if target is None:
                raise UsageError(f"previous-champion: model {name!r} has none to roll back to")
        else:
            assert version is not None
            target = registry.version_info(name, version)
        if target.benchmark != benchmark:
            raise UsageError(
                f"version: {target.uri} was trained on {target.benchmark}, not {benchmark}"
            )
        if target.version == champion.version:
            raise UsageError(f"version: {target.uri} is already the champion")
        scenarios = paired_scenarios(benchmark, 1000, archive_store.load_archive(benchmark))
        decision = evaluate_pair(champion, target, scenarios, _gate(0.05, 0.05))  # type: ignore[arg-type]
    except (UsageError, registry.RegistryError) as error:
        raise fail(str(error)) from None
    _show(decision, champion.uri, target.uri)
    registry.set_champion(name, target.version)
    record_decision(decision, champion, target)
    out.print(f"champion now {target.uri} (previous-champion {champion.uri})", highlight=False)


@app.command()
def promote(
    version: Annotated[str, typer.Argument(help="Registered version to make the champion.")],
    benchmark: Benchmark = "lunar-lander",
    method: Method = "gc",
) -> None:
    """Make a version the champion by hand, after showing the gate's paired evaluation."""
    _move(benchmark, method, version, to_previous=False)


@app.command()
def rollback(benchmark: Benchmark = "lunar-lander", method: Method = "gc") -> None:
    """Give ``champion`` back to ``previous-champion``, after showing the evaluation."""
    _move(benchmark, method, None, to_previous=True)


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
    archive = add_runs(benchmarks.pop(), [str(d) for d in run_dirs])
    out.print(
        f"{archive.benchmark} failure archive: version {archive.version}, "
        f"{len(archive.entries)} scenarios",
        highlight=False,
    )
