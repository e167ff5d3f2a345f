"""The Prefect tasks that end a training run: the final test of the last and the selected
policy, the registered model and the results (finalize), and what closes or rewinds a run's
MLflow record (`mark_failed`, `roll_back`)."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
from prefect import get_run_logger, task
from prefect.artifacts import create_markdown_artifact
from prefect.cache_policies import NO_CACHE

from experiments.store import ExperimentStore
from gc_lib.benchmarks import make_env
from gc_lib.benchmarks.options import env_kwargs
from gc_lib.results.reporting import epochs_markdown
from gc_lib.results.run_store import RunStore
from gc_lib.rl.evaluation import play, summarize
from gc_lib.rl.rollout import EpisodeResult
from gc_lib.rl.scenarios import held_out_scenarios
from schemas.config import RunConfig
from schemas.naming import artifact_key
from schemas.results import (
    FinalTest,
    RunHandle,
    RunManifest,
    RunSummary,
)
from tasks import registry, tracking
from tasks.run_identity import bind
from tasks.stages import epoch_policy, run_context


def _example_observations(config: RunConfig, store: RunStore, count: int = 4) -> np.ndarray:
    env = make_env(config.benchmark, **env_kwargs(config))
    observations = [env.reset(options={"genome": g})[0] for g in store.read_test_set()[:count]]
    env.close()
    return np.stack(observations).astype(np.float32)


def final_test_epochs(manifest: RunManifest, config: RunConfig) -> list[int]:
    """The epochs the final test still has to play: the last and the selected one (once
    each), none without a final test set or when the manifest's final test already scored
    them on a set of the configured size."""
    if not config.final_test_set_size:
        return []
    selected = manifest.selected_epoch
    done = manifest.final_test
    if (
        done is not None
        and done.final_epoch in (None, manifest.last_epoch)
        and done.selected_epoch == selected
        and done.scenarios == config.final_test_set_size
    ):
        return []
    return list(dict.fromkeys((manifest.last_epoch, selected)))


@task(name="final-test-part", retries=1, retry_delay_seconds=2, cache_policy=NO_CACHE)
def final_test_part_task(
    handle: RunHandle, epoch: int, start: int = 0, stop: int | None = None
) -> list[EpisodeResult]:
    """``epoch``'s policy on the final test set's scenarios ``start`` to ``stop`` (None: to
    the end; writes nothing): the final test split over a lone run's processes. A scenario
    plays the same in any slice (`gc_lib.rl.policies.act`), so the slices joined in order are
    the whole set's results."""
    store, config = run_context(handle)
    scenarios = held_out_scenarios(config.benchmark, config.final_test_set_size)[start:stop]
    policy = epoch_policy(config, store, epoch)
    return play(config.benchmark, [(policy, scenarios)], env_kwargs(config), config.rollout_envs)[0]


@task(name="final-test", retries=1, retry_delay_seconds=2, cache_policy=NO_CACHE)
def final_test_task(
    handle: RunHandle, played: dict[int, list[EpisodeResult]] | None = None
) -> FinalTest | None:
    """Test the final and the validation-selected policies on the final test set (once).

    Args:
        handle: the run.
        played: epochs' results on the whole final test set played already
            (`final_test_part_task`); the others are played here.
    """
    logger = get_run_logger()
    store, config = run_context(handle)
    manifest = store.read_manifest()
    epochs = final_test_epochs(manifest, config)
    if not epochs:
        return manifest.final_test
    selected = manifest.selected_epoch
    scenarios = held_out_scenarios(config.benchmark, config.final_test_set_size)
    played = dict(played or {})
    todo = [epoch for epoch in epochs if epoch not in played]
    jobs = [(epoch_policy(config, store, epoch), scenarios) for epoch in todo]
    results = play(config.benchmark, jobs, env_kwargs(config), config.rollout_envs)
    played |= zip(todo, results, strict=True)
    evaluated = {epoch: summarize(played[epoch]) for epoch in epochs}
    final_test = FinalTest(
        scenarios=len(scenarios),
        final_epoch=manifest.last_epoch,
        selected_epoch=selected,
        final=evaluated[manifest.last_epoch],
        selected=evaluated[selected],
    )
    manifest.final_test = final_test
    store.write_manifest(manifest)
    tracking.log_final_test(handle.mlflow_run_id, final_test)
    logger.info(
        "final test on %d scenarios: last epoch %.2f%% failures, selected epoch %d %.2f%%",
        len(scenarios),
        100 * final_test.final.failure_rate,
        selected,
        100 * final_test.selected.failure_rate,
    )
    return final_test


def _recorded_rates(manifest: RunManifest) -> dict[str, float]:
    """The selected policy's validation failure rate and its test failure rate (the final
    test's where there is one), for the registered version's tags."""
    record = next(r for r in manifest.epochs if r.epoch == manifest.selected_epoch)
    rates = {"test_failure_rate": record.evaluation.failure_rate}
    if manifest.final_test is not None:
        rates["test_failure_rate"] = manifest.final_test.selected.failure_rate
        rates["test_scenarios"] = float(manifest.final_test.scenarios)
    if record.validation is not None:
        rates["validation_failure_rate"] = record.validation.failure_rate
    return rates


@task(name="finalize-run", retries=1, retry_delay_seconds=2, cache_policy=NO_CACHE)
def finalize_run(handle: RunHandle, register_model: bool = True) -> RunSummary:
    """Log the selected policy (pyfunc, registered), the results table and plot; close the run.

    The selected policy is the epoch `select_epoch` picks on the validation set (the last
    epoch without one).
    """
    logger = get_run_logger()
    store, config = run_context(handle)
    manifest = store.read_manifest()
    if register_model and manifest.registered_model is None:
        policy = store.policy_path(manifest.selected_epoch)
        manifest.registered_model = registry.log_policy_model(
            handle.mlflow_run_id,
            policy,
            config,
            _example_observations(config, store),
            manifest.selected_epoch,
            _recorded_rates(manifest),
        )
        store.write_manifest(manifest)
        logger.info("registered the final policy as %s", manifest.registered_model)
    tracking.log_results(handle.mlflow_run_id, manifest)
    key = f"{config.benchmark}-{ExperimentStore.run_name(config.name, config.seed)}"
    create_markdown_artifact(
        key=artifact_key(key),
        markdown=(
            f"# {key}\n\nMLflow run `{handle.mlflow_run_id}`\n\n{epochs_markdown(manifest.epochs)}"
        ),
        description="Per-epoch test failure rate and reward",
    )
    tracking.finish_run(handle.mlflow_run_id)
    return store.summary()


def roll_back(run_dir: str | Path, epoch: int) -> RunManifest:
    """Continue ``run_dir`` from committed ``epoch``: the later epochs are forgotten, and the
    run goes on in a new MLflow run holding epochs 1..``epoch`` (MLflow cannot delete metric
    points; the old run is tagged ``rolled_back_to``, the new one ``rolled_back_from``).

    Raises `RollbackError` naming the epochs it can roll back to.
    """
    store = RunStore(run_dir)
    store.verify_checkpoint(epoch)
    bind(store, store.read_manifest())  # a copy rolls back its own MLflow run, not the original's
    manifest = store.rollback(epoch)
    old = manifest.mlflow_run_id
    manifest.mlflow_run_id = tracking.start_run(
        manifest.config, store.root, manifest.code_versions, manifest.hosts
    )
    tracking.link_rollback(old, manifest.mlflow_run_id, epoch)
    store.write_manifest(manifest)
    tracking.log_epochs_once(manifest.mlflow_run_id, manifest.epochs, store)
    tracking.finish_run(manifest.mlflow_run_id, status="KILLED")  # resume reopens it
    return manifest


def mark_failed(handle: RunHandle, status: str = "FAILED") -> None:
    """Close the MLflow run of an interrupted or failed flow (its committed epochs stay).

    It runs while another error propagates: if MLflow cannot be reached, that is only logged,
    so the original error is the one reported.
    """
    try:
        tracking.finish_run(handle.mlflow_run_id, status=status)
    except Exception as error:
        logging.getLogger(__name__).warning(
            "could not mark MLflow run %s %s: %s", handle.mlflow_run_id, status, error
        )
