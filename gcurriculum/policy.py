"""``evaluate``, ``replay`` and ``stress``: a trained policy (a registered model or a
checkpoint) on held-out scenarios, on one scenario, or searched for the scenarios it fails."""

from __future__ import annotations

# The commands import what they run inside their bodies (see gcurriculum/__init__.py): --help
# and a refused input answer before torch, JAX, Prefect's engine or MLflow load.
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from flows.console import err, evaluation_table, out, replay_table
from gcurriculum.support import UsageError, check_choice, check_output_dir, check_output_file, fail
from schemas import BENCHMARK_IDS
from schemas.naming import benchmark_of_model

if TYPE_CHECKING:
    from gc_lib.results.policy_source import LoadedPolicy

app = typer.Typer()


def _load_policy(
    model_uri: str | None, checkpoint: Path | None, benchmark: str | None
) -> LoadedPolicy:
    """A `LoadedPolicy` from a model URI or a checkpoint, checked against the benchmark."""
    if (model_uri is None) == (checkpoint is None):
        raise UsageError("give exactly one of --model-uri and --checkpoint")
    from gc_lib.results.policy_source import LoadedPolicy, check_fits, load_checkpoint

    if model_uri is not None:
        from gc_lib.benchmarks.options import env_kwargs_of_record
        from tasks.tracking import load_registered_policy

        predict, model_config = load_registered_policy(model_uri)
        options = env_kwargs_of_record(model_config.get("environment"))
        trained_on = model_config.get("benchmark") or benchmark_of_model(model_uri)
        loaded = LoadedPolicy(predict, benchmark or trained_on, options)
    else:
        assert checkpoint is not None
        loaded = load_checkpoint(checkpoint, benchmark)
    source = "model_uri" if model_uri is not None else "checkpoint"
    check_fits(loaded.policy, loaded.benchmark or "lunar-lander", source)
    return loaded


def _policy_errors() -> tuple[type[Exception], ...]:
    from gc_lib.results.policy_source import PolicySourceError
    from tasks.tracking import ModelUriError

    return (UsageError, PolicySourceError, ModelUriError)


@app.command()
def evaluate(
    model_uri: Annotated[
        str | None, typer.Option(help="e.g. models:/gcurriculum-lunar-lander-gc/1")
    ] = None,
    checkpoint: Annotated[
        Path | None, typer.Option(help="policy.zip, an epoch dir or a run dir.")
    ] = None,
    benchmark: Annotated[
        str | None, typer.Option(help="Benchmark (default: the run's, or lunar-lander).")
    ] = None,
    episodes: Annotated[int, typer.Option(min=1, help="Size of the held-out test set.")] = 500,
    max_episode_steps: Annotated[
        int | None, typer.Option(min=1, help="Step budget per episode.")
    ] = None,
    envs: Annotated[int, typer.Option(min=1, help="Environments stepped together.")] = 100,
    as_json: Annotated[bool, typer.Option("--json", help="Print the result as JSON.")] = False,
) -> None:
    """Failure rate and reward (± standard errors) of a policy on the held-out test set."""
    try:
        if benchmark is not None:
            check_choice("benchmark", benchmark, BENCHMARK_IDS)
        loaded = _load_policy(model_uri, checkpoint, benchmark)
    except _policy_errors() as error:
        raise fail(str(error)) from None
    from gc_lib.benchmarks.registry import episode_budget
    from gc_lib.rl.evaluation import evaluate as evaluate_policy
    from gc_lib.rl.scenarios import held_out_scenarios
    from gc_lib.system.threads import single_core

    single_core()
    bench = loaded.benchmark or "lunar-lander"
    options = loaded.options(max_episode_steps)
    scenarios = held_out_scenarios(bench, episodes)
    with err.status(f"evaluating on {episodes} held-out {bench} scenarios..."):
        result = evaluate_policy(bench, loaded.policy, scenarios, options, envs)
    if as_json:
        out.print_json(result.model_dump_json())
        return
    out.print(evaluation_table(result, bench, episode_budget(bench, **options)))


@app.command()
def replay(
    genome_file: Annotated[Path, typer.Argument(help="Genome JSON ({benchmark, seed, genes}).")],
    model_uri: Annotated[str | None, typer.Option(help="Registered model URI.")] = None,
    checkpoint: Annotated[
        Path | None, typer.Option(help="policy.zip, an epoch dir or a run dir.")
    ] = None,
    index: Annotated[
        int | None, typer.Option(help="Genome index when the file is a curriculum.")
    ] = None,
    max_episode_steps: Annotated[int | None, typer.Option(min=1, help="Step budget.")] = None,
    record: Annotated[
        Path | None, typer.Option(help="Write the realised genome (every draw) here.")
    ] = None,
    render: Annotated[Path | None, typer.Option(help="Render the episode to this .gif.")] = None,
) -> None:
    """Replay one scenario with a policy and print how it ends."""
    from schemas.genome import GenomeFileError, read_genome_file

    try:
        genome = read_genome_file(genome_file, index)
        if render is not None and render.suffix.lower() != ".gif":
            raise UsageError(f"render: only .gif output is supported, got {render.name!r}")
        if render is not None:
            check_output_file("render", render)
        if record is not None:
            check_output_file("record", record)
        loaded = _load_policy(model_uri, checkpoint, genome.benchmark)
    except (GenomeFileError, *_policy_errors()) as error:
        raise fail(str(error)) from None
    from gc_lib.rl.replay import RenderError, replay_genome

    try:
        result = replay_genome(
            genome,
            loaded.policy,
            render_to=render,
            env_options=loaded.options(max_episode_steps),
        )
    except RenderError as error:
        raise fail(f"render: {error}") from None
    out.print(
        replay_table(
            genome,
            result.outcome,
            result.failed,
            result.reward,
            result.length,
            result.genes_used,
            result.scenario,
        )
    )
    if record is not None:
        result.recorded.save(record)
        out.print(f"realised genome written to {record}", highlight=False)
    if render is not None:
        out.print(f"rendered {result.length} steps to {render}", highlight=False)


@app.command()
def stress(
    model_uri: Annotated[
        str | None, typer.Option(help="e.g. models:/gcurriculum-lunar-lander-gc/1")
    ] = None,
    checkpoint: Annotated[
        Path | None, typer.Option(help="policy.zip, an epoch dir, a run dir or a record.")
    ] = None,
    benchmark: Annotated[
        str | None, typer.Option(help="Benchmark (default: the run's, or lunar-lander).")
    ] = None,
    budget: Annotated[
        int,
        typer.Option(min=1, max=100_000_000, help="Environment steps per searcher and seed."),
    ] = 100_000,
    seeds: Annotated[int, typer.Option(min=1, max=100, help="Seeds 0..N-1, each searcher.")] = 3,
    preset: Annotated[
        str, typer.Option(help="Whose GA settings (population, breeding) the GA searches with.")
    ] = "paper",
    max_episode_steps: Annotated[
        int | None, typer.Option(min=1, help="Step budget per episode.")
    ] = None,
    out_dir: Annotated[
        Path, typer.Option("--out", help="Folder for stress.json, stress.md and failures/.")
    ] = Path("stress"),
    log: Annotated[bool, typer.Option(help="Log the test as an MLflow run.")] = True,
) -> None:
    """Stress-test a policy: search its failing scenarios within an environment-step budget,
    by the GA and by random draws on each seed, and report the failures each finds per 1000
    steps; the failing scenarios are kept (replay one with ``gcurriculum replay FILE --index
    I``) and logged to MLflow."""
    from schemas.presets import PRESET_NAMES, ConfigError, build_config

    try:
        if benchmark is not None:
            check_choice("benchmark", benchmark, BENCHMARK_IDS)
        check_choice("preset", preset, PRESET_NAMES)
        check_output_dir("out", out_dir)
        loaded = _load_policy(model_uri, checkpoint, benchmark)
        bench = loaded.benchmark or "lunar-lander"
        ga = build_config(bench, preset).ga
    except (ConfigError, *_policy_errors()) as error:
        raise fail(str(error)) from None
    from gc_lib.ga.stress import StressRun, stress_test
    from gc_lib.rl.rollout import RolloutPool
    from gc_lib.system.host import host_description
    from gc_lib.system.threads import single_core
    from schemas import Curriculum
    from schemas.stress import StressReport, StressSearch

    single_core()
    failures = out_dir / "failures"
    failures.mkdir(parents=True, exist_ok=True)
    searches: list[StressSearch] = []

    def keep(run: StressRun) -> None:
        path = failures / f"{run.searcher}-seed{run.seed}.json"
        curriculum = Curriculum(
            benchmark=bench,
            epoch=0,
            method=f"stress-{run.searcher}",
            genomes=[r.genome for r in run.failures],
            realised=[r.realised for r in run.failures],
        )
        path.write_text(curriculum.model_dump_json(indent=1))
        search = StressSearch(
            searcher=run.searcher,
            seed=run.seed,
            env_steps=run.env_steps,
            episodes=run.episodes,
            iterations=run.iterations,
            failures=len(run.failures),
            lineages=run.lineages,
            mean_distance=run.mean_distance,
            failures_file=str(path.relative_to(out_dir)),
        )
        searches.append(search)
        err.print(
            f"seed {run.seed} {run.searcher}: {search.failures} failures in {search.lineages} "
            f"lineage(s), {run.env_steps:,} steps ({search.per_1000_steps:.2f} per 1000)",
            highlight=False,
        )

    source = model_uri if model_uri is not None else str(checkpoint)
    with RolloutPool(bench, ga.population_size, **loaded.options(max_episode_steps)) as pool:
        stress_test(
            pool, loaded.policy, ga, seeds=list(range(seeds)), env_step_budget=budget, on_run=keep
        )
    report = StressReport(
        benchmark=bench,
        source=source,
        env_step_budget=budget,
        population_size=ga.population_size,
        seeds=list(range(seeds)),
        searches=searches,
        host=host_description(),
    )
    from experiments.stress_table import stress_markdown

    table = stress_markdown(report)
    (out_dir / "stress.json").write_text(report.model_dump_json(indent=2))
    (out_dir / "stress.md").write_text(table)
    out.print(table, end="", highlight=False, markup=False, soft_wrap=True)
    if log:
        from tasks.tracking import log_stress

        run_id = log_stress(report, table, out_dir)
        out.print(f"stress test MLflow run id {run_id}", highlight=False)
    out.print(
        f"wrote {out_dir / 'stress.json'}, {out_dir / 'stress.md'}, {failures}/", highlight=False
    )
