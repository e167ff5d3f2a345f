"""``gcurriculum``: train, resume, evaluate and replay from the command line.

Every input is validated before anything runs: a bad value prints one line naming the field
and exits with code 2, with nothing written to MLflow or the run directory.
"""

from __future__ import annotations

import os
from collections import Counter
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from pydantic import ValidationError

import flows  # noqa: F401  (quiet Prefect defaults before Prefect is imported)
from flows.cli_retrain import register_retrain_commands
from flows.cli_stack import register_stack_commands
from flows.cli_support import UsageError, fail, interruptible, parse_overrides
from flows.console import err, evaluation_table, out, print_summary, replay_table
from schemas import BENCHMARK_IDS
from schemas.benchmark import EPISODE_BUDGETS
from schemas.config import RunConfig
from schemas.naming import benchmark_of_model
from schemas.presets import PRESET_NAMES, ConfigError, build_config, format_validation_error

if TYPE_CHECKING:
    from gc_lib.policy_source import LoadedPolicy

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="Robust RL via Genetic Curriculum: train, evaluate and replay scenario genomes.",
)


def _check_choice(name: str, value: str, choices: tuple[str, ...]) -> None:
    if value not in choices:
        raise UsageError(f"{name}: unknown {name} {value!r} (known: {', '.join(choices)})")


def _check_warm_start(config: RunConfig) -> None:
    """A bad ``init_from`` in one line, before Prefect starts or anything is written."""
    if config.init_from is None:
        return
    from gc_lib.training import warm_start_source

    try:
        warm_start_source(config)
    except ValueError as error:
        raise UsageError(str(error)) from None


def _run_training(config: RunConfig, run_dir: str, register: bool) -> None:
    """Run the training flow; on Ctrl-C say how to continue (committed epochs are kept)."""
    from flows.genetic_curriculum import genetic_curriculum
    from gc_lib.run_store import RunDirBusy, RunStore

    try:
        RunStore(run_dir).check_free()  # fail fast, before Prefect starts
    except RunDirBusy as error:
        raise fail(f"run_dir: {error}") from None
    with interruptible(f"the committed epochs are kept in {run_dir}", f"resume {run_dir}"):
        summary = genetic_curriculum(config, run_dir, register)
    print_summary(summary)


@app.command()
def train(
    benchmark: Annotated[
        str, typer.Option(help=f"One of: {', '.join(BENCHMARK_IDS)}.")
    ] = "lunar-lander",
    method: Annotated[str, typer.Option(help="gc (Genetic Curriculum) or base.")] = "gc",
    preset: Annotated[str, typer.Option(help=f"One of: {', '.join(PRESET_NAMES)}.")] = "demo",
    seed: Annotated[int, typer.Option(help="Run seed.")] = 0,
    epochs: Annotated[int | None, typer.Option(help="Override the preset's epochs.")] = None,
    set_: Annotated[
        list[str] | None,
        typer.Option("--set", help="Override a config field: KEY=VALUE, e.g. ga.mutation_prob=0.2"),
    ] = None,
    run_dir: Annotated[
        Path | None, typer.Option(help="Run directory (default: a new one under runs/).")
    ] = None,
    register: Annotated[bool, typer.Option(help="Register the final policy in MLflow.")] = True,
    env_id: Annotated[
        str | None,
        typer.Option(
            help="Train on this gymnasium environment instead of a built-in benchmark, e.g. "
            "Pendulum-v1 or my_package:MyEnv-v0: its scenario is what it draws from np_random."
        ),
    ] = None,
    failure: Annotated[
        str | None,
        typer.Option(
            help="--env-id: when an episode fails: terminated (default), return_below=R, "
            "info=KEY or function=module:fn, optionally ,timeout=failure."
        ),
    ] = None,
) -> None:
    """Train one (method, seed) run; progress per epoch and GA iteration, then a result table."""
    try:
        overrides = parse_overrides(set_ or [])
        if epochs is not None:
            overrides["epochs"] = epochs
        if failure is not None and env_id is None:
            raise UsageError("failure: only with --env-id (built-in benchmarks define their own)")
        if env_id is not None:
            benchmark = env_id
            if failure is not None:
                overrides["env.failure"] = _parse_failure(failure)
        config = build_config(benchmark, preset, method=method, seed=seed, overrides=overrides)
        if run_dir is not None and (run_dir / "manifest.json").exists():
            raise UsageError(
                f"run_dir: {run_dir} already holds a run; use `gcurriculum resume {run_dir}`"
            )
        _check_environment(config)
        _check_warm_start(config)
    except (ConfigError, UsageError) as error:
        raise fail(str(error)) from None
    from flows.genetic_curriculum import default_run_dir

    _run_training(config, str(run_dir) if run_dir else default_run_dir(config), register)


def _parse_failure(text: str) -> dict[str, Any]:
    from schemas.config import FailureSpec

    try:
        return FailureSpec.parse(text).model_dump()
    except ValidationError as error:
        raise UsageError(f"failure: {format_validation_error(error)}") from None
    except ValueError as error:
        raise UsageError(f"failure: {error}") from None


def _check_environment(config: RunConfig) -> None:
    """A gymnasium environment: it can be made, its failure function imported, and the base
    algorithm (SAC / TD3) can act in it (a Box action space)."""
    from schemas.benchmark import is_builtin

    if is_builtin(config.benchmark):
        return
    import gymnasium as gym

    from gc_lib.benchmarks import make_env
    from gc_lib.training import env_kwargs

    try:
        env = make_env(config.benchmark, **env_kwargs(config))
    except ValueError as error:
        raise UsageError(str(error)) from None
    space = env.action_space
    env.close()
    if not isinstance(space, gym.spaces.Box):
        raise UsageError(
            f"env_id: {config.benchmark} has a {type(space).__name__} action space; the base "
            f"algorithms ({config.agent.algorithm.upper()}, SAC / TD3) need a Box"
        )


def _read_spec(path: Path) -> dict[str, Any]:
    """A comparison spec (TOML: the fields of `CompareConfig`)."""
    import tomllib

    try:
        return tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise UsageError(f"spec: {path} does not exist") from None
    except tomllib.TOMLDecodeError as error:
        raise UsageError(f"spec: {path} is not valid TOML ({error})") from None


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
) -> None:
    """Train methods (or variants) × seeds with one preset; print and log the paper's tables.

    Runs go to a local Dask cluster, one single-threaded worker per core (or --address);
    several processes can also share one --dir: each trains the runs no other holds.
    """
    from schemas.config import CompareConfig

    try:
        fields: dict[str, Any] = _read_spec(spec_file) if spec_file is not None else {}
        fields.setdefault("benchmark", "lunar-lander")
        if spec_file is None:
            fields["methods"] = ["gc", "base"]
        given = {"benchmark": benchmark, "seeds": seeds, "preset": preset}
        fields.update({k: v for k, v in given.items() if v is not None})
        if methods is not None:
            fields["methods"] = [m.strip() for m in methods.split(",") if m.strip()]
        fields["overrides"] = {**fields.get("overrides", {}), **parse_overrides(set_ or [])}
        spec = CompareConfig.model_validate(fields)
        from flows.compare import run_configs

        configs = run_configs(spec)
    except ValidationError as error:
        raise fail(format_validation_error(error)) from None
    except (ConfigError, UsageError) as error:
        raise fail(str(error)) from None
    from flows.compare import compare_methods

    err.print(
        f"comparing {len(configs)} runs: {', '.join(spec.labels())}, {spec.preset} preset",
        highlight=False,
    )
    from flows.compare import default_compare_dir

    where = str(directory) if directory else default_compare_dir(spec)
    again = f"compare {'--spec ' + str(spec_file) if spec_file else '...'} --dir {where}"
    from tasks.tracking import tracking_uri
    from tasks.tracking_server import is_sqlite

    if address is not None and is_sqlite(tracking_uri()):
        raise fail(
            "address: a Dask cluster's workers need MLFLOW_TRACKING_URI to be a tracking "
            "server, not a SQLite file"
        )
    with interruptible(f"finished runs and committed epochs are kept in {where}", again):
        summary = compare_methods(spec, where, workers, address)
    from gc_lib.comparison import ablation_markdown, results_markdown

    out.print(results_markdown(summary.rows, summary.benchmark), highlight=False)
    out.print(ablation_markdown(summary.rows), highlight=False)
    out.print(f"comparison MLflow run id {summary.mlflow_run_id}", highlight=False)
    for failure in summary.failed:
        err.print(f"run {failure.run_dir} failed: {failure.error}", highlight=False)
    if summary.failed:
        raise typer.Exit(code=1)


@app.command()
def resume(
    run_dir: Annotated[Path, typer.Argument(help="Run directory of an interrupted run.")],
    epochs: Annotated[int | None, typer.Option(help="Extend the run to this many epochs.")] = None,
    from_epoch: Annotated[
        int | None,
        typer.Option(
            help="Roll back to this committed epoch first (the newest two keep what it takes); "
            "the run continues in a new MLflow run."
        ),
    ] = None,
    register: Annotated[bool, typer.Option(help="Register the final policy in MLflow.")] = True,
) -> None:
    """Continue a run after its last committed epoch (same MLflow run)."""
    from gc_lib.run_store import (
        CheckpointError,
        RollbackError,
        RunDirBusy,
        RunDirError,
        RunStore,
    )

    store = RunStore(run_dir)
    try:
        manifest = store.read_manifest()
        if manifest.tracking_uri and not os.environ.get("MLFLOW_TRACKING_URI"):
            os.environ["MLFLOW_TRACKING_URI"] = manifest.tracking_uri  # resume from anywhere
        config = manifest.config
        if epochs is not None:
            committed = from_epoch if from_epoch is not None else manifest.last_epoch
            if epochs < committed:
                raise UsageError(f"epochs: {epochs} is fewer than the {committed} committed")
            config = config.model_copy(update={"epochs": epochs})
        if from_epoch is not None:
            store.check_free()
            from tasks.stages import roll_back

            roll_back(run_dir, from_epoch)
        else:
            store.verify_checkpoint(manifest.last_epoch)
    except (RunDirError, CheckpointError, RollbackError, UsageError) as error:
        raise fail(str(error)) from None
    except RunDirBusy as error:
        raise fail(f"run_dir: {error}") from None
    _run_training(config, str(run_dir), register)


def _load_policy(
    model_uri: str | None, checkpoint: Path | None, benchmark: str | None
) -> LoadedPolicy:
    """A `LoadedPolicy` from a model URI or a checkpoint, checked against the benchmark."""
    if (model_uri is None) == (checkpoint is None):
        raise UsageError("give exactly one of --model-uri and --checkpoint")
    from gc_lib.policy_source import LoadedPolicy, check_fits, load_checkpoint

    if model_uri is not None:
        from gc_lib.training import env_kwargs_of_record
        from tasks.tracking import load_registered_policy

        predict, model_config = load_registered_policy(model_uri)
        options = env_kwargs_of_record(model_config.get("environment"))
        steps = options.pop("max_episode_steps", None)
        trained_on = model_config.get("benchmark") or benchmark_of_model(model_uri)
        loaded = LoadedPolicy(predict, benchmark or trained_on, steps, options)
    else:
        assert checkpoint is not None
        loaded = load_checkpoint(checkpoint, benchmark)
    source = "model_uri" if model_uri is not None else "checkpoint"
    check_fits(loaded.policy, loaded.benchmark or "lunar-lander", source)
    return loaded


def _policy_errors() -> tuple[type[Exception], ...]:
    from gc_lib.policy_source import PolicySourceError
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
            _check_choice("benchmark", benchmark, BENCHMARK_IDS)
        loaded = _load_policy(model_uri, checkpoint, benchmark)
    except _policy_errors() as error:
        raise fail(str(error)) from None
    from gc_lib.evaluation import summarize
    from gc_lib.rollout import RolloutPool
    from gc_lib.scenarios import held_out_scenarios
    from gc_lib.threads import single_core

    single_core()
    bench = loaded.benchmark or "lunar-lander"
    steps = max_episode_steps or loaded.max_episode_steps or EPISODE_BUDGETS.get(bench)
    options = {**loaded.env_options, **({"max_episode_steps": steps} if steps else {})}
    scenarios = held_out_scenarios(bench, episodes)
    with (
        RolloutPool(bench, min(envs, episodes), **options) as pool,
        err.status(f"evaluating on {episodes} held-out {bench} scenarios..."),
    ):
        result = summarize(pool.run(scenarios, loaded.policy))
    if as_json:
        out.print_json(result.model_dump_json())
        return
    out.print(evaluation_table(result, bench, steps or pool.envs[0].max_episode_steps))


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
        loaded = _load_policy(model_uri, checkpoint, genome.benchmark)
    except (GenomeFileError, *_policy_errors()) as error:
        raise fail(str(error)) from None
    from gc_lib.replay import RenderError, replay_genome

    steps = max_episode_steps or loaded.max_episode_steps or EPISODE_BUDGETS.get(genome.benchmark)
    try:
        result = replay_genome(
            genome,
            loaded.policy,
            max_episode_steps=steps,
            render_to=render,
            env_options=loaded.env_options,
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
def report(
    run_dirs: Annotated[list[Path], typer.Argument(help="Run directories to tabulate together.")],
    out_dir: Annotated[
        Path, typer.Option("--out", help="Directory for results.md and curves.png.")
    ],
    labels: Annotated[
        str | None,
        typer.Option(
            help="Comma-separated row name per run dir (runs sharing one are pooled as seeds); "
            "default: each run's method."
        ),
    ] = None,
) -> None:
    """Tabulate finished or partial runs (no training): per-method table, curves, epochs."""
    from gc_lib.comparison_report import write_comparison
    from gc_lib.run_store import RunDirError, RunStore

    names = [x.strip() for x in labels.split(",")] if labels is not None else None
    if names is not None and (len(names) != len(run_dirs) or not all(names)):
        raise fail(f"labels: {len(names)} label(s) for {len(run_dirs)} run directories")
    try:
        runs = [RunStore(d).summary() for d in run_dirs]
    except RunDirError as error:
        raise fail(str(error).replace("run_dir:", "run_dirs:", 1)) from None
    if names is not None:
        runs = [r.model_copy(update={"label": n}) for r, n in zip(runs, names, strict=True)]
    runs = [r for r in runs if r.epochs]
    rows_of = Counter((r.label, r.seed) for r in runs)
    twice = [key for key, n in rows_of.items() if n > 1]
    if twice:
        label, seed = twice[0]
        raise fail(f"run_dirs: two runs of {label} with seed {seed}; name them apart with --labels")
    if not runs:
        raise fail("run_dirs: none of these runs has a committed epoch yet")
    benchmarks = {r.benchmark for r in runs}
    if len(benchmarks) > 1:
        raise fail(f"run_dirs: runs of several benchmarks ({', '.join(sorted(benchmarks))})")
    labels = list(dict.fromkeys(r.label for r in runs))
    title = f"{runs[0].benchmark}: {', '.join(labels)}"
    files = write_comparison(runs, labels, out_dir, title, per_run_tables=True)
    out.print(files.results_md, highlight=False)
    written = [out_dir / "results.md", files.curves, *([files.tsne] if files.tsne else [])]
    out.print(f"wrote {', '.join(map(str, written))}", highlight=False)


@app.command("show-config")
def show_config(
    benchmark: Annotated[str, typer.Option()] = "lunar-lander",
    preset: Annotated[str, typer.Option()] = "demo",
    method: Annotated[str, typer.Option()] = "gc",
    set_: Annotated[list[str] | None, typer.Option("--set")] = None,
) -> None:
    """Print the full, validated configuration a train command would use."""
    try:
        config = build_config(
            benchmark, preset, method=method, overrides=parse_overrides(set_ or [])
        )
    except (ConfigError, UsageError) as error:
        raise fail(str(error)) from None
    out.print_json(config.model_dump_json())


@app.command()
def serve(
    benchmark: Annotated[str, typer.Option()] = "lunar-lander",
    method: Annotated[str, typer.Option()] = "gc",
    preset: Annotated[str, typer.Option()] = "demo",
    seed: Annotated[int, typer.Option()] = 0,
    set_: Annotated[list[str] | None, typer.Option("--set")] = None,
    name: Annotated[str | None, typer.Option(help="Deployment name.")] = None,
    cron: Annotated[str | None, typer.Option(help='Schedule, e.g. "0 3 * * *".')] = None,
    timezone: Annotated[str, typer.Option(help="Time zone of the schedule.")] = "UTC",
    retrain: Annotated[
        bool,
        typer.Option(
            "--retrain",
            help="Serve the retrain flow (champion/challenger gate, one run at a time) instead "
            "of plain training.",
        ),
    ] = False,
    epochs: Annotated[int, typer.Option(help="--retrain: epochs per re-training.")] = 2,
) -> None:
    """Serve a Prefect deployment from this machine (runs on demand or on a schedule)."""
    try:
        overrides = parse_overrides(set_ or [])
        config = build_config(benchmark, preset, method=method, seed=seed, overrides=overrides)
        if cron is not None:
            from prefect.client.schemas.schedules import CronSchedule

            CronSchedule(cron=cron, timezone=timezone)
        if retrain:
            from schemas.promotion import RetrainConfig

            request = RetrainConfig(
                benchmark=config.benchmark,
                method=config.method,
                preset=preset,
                epochs=epochs,
                overrides=overrides,
            )
    except (ConfigError, UsageError) as error:
        raise fail(str(error)) from None
    except ValidationError as error:
        raise fail(format_validation_error(error)) from None
    from flows.deployments import retrain_deployment, serve_deployment, training_deployment

    if retrain:
        serve_deployment(retrain_deployment(request, name, cron, timezone))
    else:
        serve_deployment(training_deployment(config, name, cron))


@app.command("config-reference")
def config_reference_command() -> None:
    """Print the configuration reference (Markdown) generated from the config models."""
    from schemas.reference import config_reference

    print(config_reference())


register_retrain_commands(app)
register_stack_commands(app)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
