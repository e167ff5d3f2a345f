"""MLflow tracking for the pipeline: experiments, runs, per-epoch metrics, artifacts, models.

One experiment per benchmark (``gcurriculum-<benchmark>``), one run per (method, seed)
training. Run ids are always passed explicitly (`MlflowClient`), never through MLflow's
thread-local active run, so tasks on any thread or worker log to the right run.
The tracking URI is ``MLFLOW_TRACKING_URI`` when set, else SQLite ``mlflow.db`` in the
working directory (`tasks.tracking_store`); a new SQLite store is created by one process at a
time (`tasks.tracking_client`).
"""

from __future__ import annotations

import json
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import mlflow
import numpy as np
from mlflow import MlflowClient
from mlflow.entities import Metric, Param
from mlflow.exceptions import MlflowException

from experiments.report import ComparisonFiles
from experiments.store import ExperimentStore
from gc_lib.results.reporting import epochs_csv, epochs_markdown, training_curve
from gc_lib.results.run_store import RunStore
from schemas import metrics as M
from schemas.config import CompareConfig, RunConfig
from schemas.naming import experiment_name
from schemas.results import EpochRecord, FinalTest, RunManifest, WarmStart
from schemas.stress import StressReport
from tasks.tracking_client import client
from tasks.tracking_store import tracking_uri

EXPERIMENT_KIND = ("mlflow.experimentKind", "custom_model_development")
"""Tells MLflow 3's UI that the experiment holds training runs: it opens on the runs table,
not on the GenAI tracing page."""
NOTE = "mlflow.note.content"
"""The description MLflow's UI shows first on an experiment or run page."""
EXPERIMENT_NOTE = """Genetic Curriculum training runs, one per method x seed (run name
`<method or variant>-seed<k>`). Per-epoch metrics have step = epoch, grouped by what they
measure: **robustness/failure_rate** (held-out test set) and **robustness/reward** first;
robustness/validation_failure_rate picks the registered epoch; final_test/ holds the last and
the selected policy on the final test set; then search/ (the GA and its curriculum), timing/
and training/. Comparison runs (tag kind=comparison) hold tables and figures as artifacts
under comparison/."""


def experiment_id(mlflow_client: MlflowClient, name: str, note: str = EXPERIMENT_NOTE) -> str:
    """The experiment ``name``, created on first use, tagged as model training. Two processes
    may both find it missing (the first runs of a grid on several Dask workers): the one whose
    create loses the race reads the winner's."""
    experiment = mlflow_client.get_experiment_by_name(name)
    if experiment is None:
        try:
            return mlflow_client.create_experiment(
                name, tags={EXPERIMENT_KIND[0]: EXPERIMENT_KIND[1], NOTE: note}
            )
        except MlflowException as error:
            if error.error_code != "RESOURCE_ALREADY_EXISTS":
                raise
            experiment = mlflow_client.get_experiment_by_name(name)
            if experiment is None:
                raise
    if experiment.tags.get(EXPERIMENT_KIND[0]) != EXPERIMENT_KIND[1]:
        mlflow_client.set_experiment_tag(experiment.experiment_id, *EXPERIMENT_KIND)
    return experiment.experiment_id


def _experiment_id(mlflow_client: MlflowClient, benchmark: str) -> str:
    """The benchmark's experiment."""
    return experiment_id(mlflow_client, experiment_name(benchmark))


CODE_VERSION_TAG = "code_version"
"""The run's tag naming the code that wrote it: its manifest's versions, comma-separated."""

HOST_TAG = "host"
"""The run's tag naming the machines that computed it: its manifest's hosts, '; '-separated
(one host description holds commas)."""

UNRECORDED = "unrecorded"
"""Stands for the code or machine of a run made before manifests recorded it."""


def start_run(
    config: RunConfig,
    run_dir: Path,
    code_versions: list[str],
    hosts: list[str],
    warm_start: WarmStart | None = None,
) -> str:
    """Create the MLflow run of a training, with every config field as a param, the code that
    writes it as the tag `CODE_VERSION_TAG`, the machine as `HOST_TAG` and, for a warm start,
    what was loaded as ``warm_start.*`` tags (source, its MLflow run, config hash, epoch)."""
    mlflow_client = client()
    experiment_id = _experiment_id(mlflow_client, config.benchmark)
    run = mlflow_client.create_run(
        experiment_id,
        run_name=ExperimentStore.run_name(config.name, config.seed),
        tags={
            "benchmark": config.benchmark,
            "method": config.method,
            "label": config.name,
            "seed": str(config.seed),
            "preset": config.preset,
            "run_dir": str(run_dir.resolve()),
            CODE_VERSION_TAG: _versions_tag(code_versions),
            HOST_TAG: _hosts_tag(hosts),
            **_warm_start_tags(warm_start),
        },
    )
    params = [Param(key, value) for key, value in config.flat_params().items()]
    mlflow_client.log_batch(run.info.run_id, params=params)
    mlflow_client.log_text(run.info.run_id, config.model_dump_json(indent=2), "config.json")
    return run.info.run_id


def _warm_start_tags(warm_start: WarmStart | None) -> dict[str, str]:
    if warm_start is None:
        return {}
    fields = warm_start.model_dump(exclude_none=True)
    return {f"warm_start.{key}": str(value) for key, value in fields.items() if value != ""}


def link_rollback(old_run_id: str, new_run_id: str, epoch: int) -> None:
    """Tag both runs of a rollback to ``epoch``."""
    mlflow_client = client()
    mlflow_client.set_tag(old_run_id, "rolled_back_to", f"{new_run_id} (from epoch {epoch})")
    mlflow_client.set_tag(new_run_id, "rolled_back_from", f"{old_run_id} (epoch {epoch})")
    mlflow_client.set_terminated(old_run_id, status="KILLED")


def _versions_tag(code_versions: list[str]) -> str:
    return ", ".join(code_versions) or UNRECORDED


def _hosts_tag(hosts: list[str]) -> str:
    return "; ".join(hosts) or UNRECORDED


def tag_provenance(run_id: str, code_versions: list[str], hosts: list[str]) -> None:
    """Set the run's `CODE_VERSION_TAG` and `HOST_TAG` to every code version and machine that
    has computed it (a resume with other code or on another machine than the run's last)."""
    mlflow_client = client()
    mlflow_client.set_tag(run_id, CODE_VERSION_TAG, _versions_tag(code_versions))
    mlflow_client.set_tag(run_id, HOST_TAG, _hosts_tag(hosts))


def reopen_run(run_id: str) -> None:
    """Mark a resumed run as running again."""
    client().update_run(run_id, status="RUNNING")


EPOCH_MARKER = M.FAILURE_RATE
"""The metric whose point at ``step=epoch`` says that the epoch's batch was logged."""


def log_epochs_once(run_id: str, records: list[EpochRecord], store: RunStore) -> None:
    """Per-epoch metrics (``step=epoch``) and each epoch's curriculum, for the committed
    ``records`` not logged yet: exactly one point per metric per epoch, however often a run
    was killed, retried or resumed.

    An epoch's metrics go in one batch (one transaction in MLflow's store), after its
    curriculum artifact; whether its `EPOCH_MARKER` point exists tells whether it is logged.
    """
    mlflow_client = client()
    logged = {m.step for m in mlflow_client.get_metric_history(run_id, EPOCH_MARKER)}
    for record in records:
        if record.epoch in logged:
            continue
        curriculum = store.curriculum_path(record.epoch)
        if curriculum.exists():
            mlflow_client.log_text(
                run_id, curriculum.read_text(), f"curricula/epoch_{record.epoch:04d}.json"
            )
        now = int(time.time() * 1000)
        metrics = [
            Metric(key, float(value), now, record.epoch) for key, value in record.metrics().items()
        ]
        mlflow_client.log_batch(run_id, metrics=metrics)


def log_final_test(run_id: str, final_test: FinalTest) -> None:
    """The final test set's results (``final_test/*``: the last epoch's and the selected
    policy's)."""
    now = int(time.time() * 1000)
    values = {
        M.FINAL_FAILURE_RATE: final_test.final.failure_rate,
        M.FINAL_FAILURE_RATE_STDERR: final_test.final.failure_rate_stderr,
        M.FINAL_REWARD: final_test.final.mean_reward,
        M.SELECTED_FAILURE_RATE: final_test.selected.failure_rate,
        M.SELECTED_FAILURE_RATE_STDERR: final_test.selected.failure_rate_stderr,
        M.SELECTED_REWARD: final_test.selected.mean_reward,
        M.SELECTED_EPOCH: float(final_test.selected_epoch),
    }
    client().log_batch(run_id, metrics=[Metric(k, float(v), now, 0) for k, v in values.items()])


def log_renders(run_id: str, epoch: int, gifs: list[Path]) -> None:
    """GIFs of failing test scenarios, under ``renders/epoch_NNNN/``."""
    mlflow_client = client()
    for gif in gifs:
        mlflow_client.log_artifact(run_id, str(gif), artifact_path=f"renders/epoch_{epoch:04d}")


def run_note(manifest: RunManifest) -> str:
    """The run's description: its outcome first (failure rate and reward), then what it was."""
    config = manifest.config
    last = manifest.epochs[-1]
    final = manifest.final_test.final if manifest.final_test else last.evaluation
    lines = [
        f"**{config.name}** on {config.benchmark}, seed {config.seed}, {config.preset} preset, "
        f"{len(manifest.epochs)} epochs of {config.steps_per_epoch} steps.",
        "",
        "| policy | test failure rate | reward | scenarios |",
        "|---|---:|---:|---:|",
        f"| last epoch ({last.epoch}) | {100 * final.failure_rate:.2f} % ± "
        f"{100 * final.failure_rate_stderr:.2f} | {final.mean_reward:.1f} ± "
        f"{final.reward_stderr:.1f} | {final.episodes} |",
    ]
    if manifest.final_test is not None:
        selected = manifest.final_test.selected
        lines.append(
            f"| selected on validation (epoch {manifest.final_test.selected_epoch}, registered) "
            f"| {100 * selected.failure_rate:.2f} % ± {100 * selected.failure_rate_stderr:.2f} "
            f"| {selected.mean_reward:.1f} ± {selected.reward_stderr:.1f} | {selected.episodes} |"
        )
    return "\n".join(lines) + "\n"


def log_results(run_id: str, manifest: RunManifest) -> None:
    """The run's description, the per-epoch table (Markdown + CSV) and the training curve."""
    mlflow_client = client()
    records = manifest.epochs
    mlflow_client.set_tag(run_id, NOTE, run_note(manifest))
    mlflow_client.log_text(run_id, epochs_markdown(records), "results/epochs.md")
    mlflow_client.log_text(run_id, epochs_csv(records), "results/epochs.csv")
    with tempfile.TemporaryDirectory() as tmp:
        title = (
            f"{manifest.config.benchmark} · {manifest.config.method} · seed {manifest.config.seed}"
        )
        plot = training_curve(records, Path(tmp) / "training_curve.png", title)
        mlflow_client.log_artifact(run_id, str(plot), artifact_path="results")


def log_comparison(
    compare: CompareConfig, files: ComparisonFiles, only_seeds: list[int] | None = None
) -> str:
    """A run of kind ``comparison`` in the benchmark's experiment, with tables and figures.
    Its ``spec.json`` and ``seeds`` param are the spec's; when it tabulates part of the spec's
    grid, the tag ``only_seeds``, the param ``trained_seeds`` and the run name say which part.
    ``trained_seeds`` of the whole grid runs to its largest row's count (a variant may have
    more seeds than the spec's ``seeds``)."""
    rows = files.rows
    mlflow_client = client()
    experiment_id = _experiment_id(mlflow_client, compare.benchmark)
    grid = compare.grid_seeds()
    chosen = ",".join(map(str, sorted(grid if only_seeds is None else only_seeds)))
    part = {} if only_seeds is None else {"only_seeds": chosen}
    total = len(grid)
    seeds_name = f"{total}seeds" if only_seeds is None else f"seeds{chosen}of{total}"
    run = mlflow_client.create_run(
        experiment_id,
        run_name=f"compare-{compare.preset}-{len(rows)}rows-{seeds_name}",
        tags={
            "kind": "comparison",
            "benchmark": compare.benchmark,
            "preset": compare.preset,
            "methods": ",".join(compare.labels()),
            "runs": ",".join(run_id for row in rows for run_id in row.run_ids),
            **part,
        },
    )
    run_id = run.info.run_id
    mlflow_client.log_batch(
        run_id,
        params=[
            Param("methods", ",".join(compare.labels())),
            Param("seeds", str(compare.seeds)),
            Param("trained_seeds", chosen),
            Param("preset", compare.preset),
            Param("overrides", json.dumps(compare.overrides, sort_keys=True)),
        ],
    )
    mlflow_client.log_text(run_id, compare.model_dump_json(indent=2), "comparison/spec.json")
    mlflow_client.log_text(run_id, files.results_md, "comparison/results.md")
    mlflow_client.log_text(run_id, files.ablation_md, "comparison/ablation.md")
    if files.paired_md:
        mlflow_client.log_text(run_id, files.paired_md, "comparison/paired.md")
    if files.over_seeds_md:
        mlflow_client.log_text(run_id, files.over_seeds_md, "comparison/over_seeds.md")
    mlflow_client.log_text(
        run_id, json.dumps([r.model_dump() for r in rows], indent=2), "comparison/rows.json"
    )
    for figure in (files.curves, files.tsne):
        if figure is not None:
            mlflow_client.log_artifact(run_id, str(figure), artifact_path="comparison")
    mlflow_client.set_terminated(run_id)
    return run_id


def log_stress(report: StressReport, table: str, directory: Path) -> str:
    """A finished stress test as one MLflow run in the benchmark's experiment (tag
    ``kind=stress``): its settings as parameters, each search's failures per 1000 steps,
    failures and lineages as metrics per seed (step = seed), the table, the record and every
    failing-scenario file as artifacts (replayable with ``gcurriculum replay``). Returns the
    run's id."""
    mlflow_client = client()
    run = mlflow_client.create_run(
        _experiment_id(mlflow_client, report.benchmark),
        run_name=f"stress-{len(report.seeds)}seeds-{report.env_step_budget}steps",
        tags={
            "kind": "stress",
            "benchmark": report.benchmark,
            "source": report.source,
            HOST_TAG: report.host,
            NOTE: table,
        },
    )
    run_id = run.info.run_id
    stamp = int(time.time() * 1000)
    mlflow_client.log_batch(
        run_id,
        params=[
            Param("env_step_budget", str(report.env_step_budget)),
            Param("population_size", str(report.population_size)),
            Param("seeds", ",".join(map(str, report.seeds))),
        ],
        metrics=[
            Metric(f"stress/{s.searcher}_failures_per_1000_steps", s.per_1000_steps, stamp, s.seed)
            for s in report.searches
        ]
        + [
            Metric(f"stress/{s.searcher}_{name}", value, stamp, s.seed)
            for s in report.searches
            for name, value in (("failures", s.failures), ("lineages", s.lineages))
        ],
    )
    mlflow_client.log_artifacts(run_id, str(directory), artifact_path="stress")
    mlflow_client.set_terminated(run_id)
    return run_id


def load_registered_policy(
    model_uri: str,
) -> tuple[Callable[[np.ndarray], np.ndarray], dict[str, Any]]:
    """The ``predict`` of a registered (or any MLflow) model and its ``model_config``
    (``benchmark``, and ``environment``: `gc_lib.rl.training.env_record`; empty for a model
    without them); `ModelUriError` in one line."""
    uri = tracking_uri()
    database = uri.removeprefix("sqlite:///")
    if uri.startswith("sqlite:///") and not Path(database).exists():  # do not create one
        raise ModelUriError(
            f"model_uri: cannot load {model_uri!r}: no MLflow database at {database} "
            "(run where the model was trained, or set MLFLOW_TRACKING_URI)"
        )
    mlflow.set_tracking_uri(uri)
    try:
        model = mlflow.pyfunc.load_model(model_uri)
    except Exception as error:  # MLflow raises many types for a bad URI
        text = str(error).strip()
        first = text.splitlines()[0] if text else type(error).__name__
        raise ModelUriError(f"model_uri: cannot load {model_uri!r}: {first}") from None

    def predict(observations: np.ndarray) -> np.ndarray:
        # the signature is float32 (as the policies act); an environment may observe float64
        return model.predict(np.asarray(observations, dtype=np.float32))

    return predict, dict(model.model_config or {})


class ModelUriError(ValueError):
    """A model URI that does not load (one-line message)."""


def finish_run(run_id: str, status: str = "FINISHED") -> None:
    client().set_terminated(run_id, status=status)


def logged_epochs(run_dir: str | Path) -> tuple[list[int], str]:
    """The epochs whose test failure rate the run's MLflow run holds (each as often as it was
    logged, sorted), and that run's status: what a fault or load check compares with the run
    directory's committed epochs."""
    run_id = RunStore(run_dir).read_manifest().mlflow_run_id
    mlflow_client = client()
    history = mlflow_client.get_metric_history(run_id, M.FAILURE_RATE)
    return sorted(m.step for m in history), mlflow_client.get_run(run_id).info.status
