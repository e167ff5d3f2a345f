"""``evaluate`` and ``replay``: a trained policy (a registered model or a checkpoint) on held-out
scenarios, or on one scenario."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from flows.cli.support import UsageError, check_choice, check_output_file, fail
from flows.console import err, evaluation_table, out, replay_table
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
