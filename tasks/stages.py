"""The Prefect tasks of a training run: prepare, then per epoch generate-curriculum -> train ->
evaluate (which commits the epoch), then finalize.

Every task takes a `RunHandle` (a path and a run id) and reads what it needs from the run
directory, so a retried task starts from the last state on disk, never from memory.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

import numpy as np
from prefect import get_run_logger, task
from prefect.artifacts import create_markdown_artifact
from prefect.cache_policies import NO_CACHE

from gc_lib.benchmarks import make_env
from gc_lib.benchmarks.options import env_kwargs
from gc_lib.methods.registry import check, get_method
from gc_lib.results.reporting import epochs_markdown
from gc_lib.results.run_store import RunStore
from gc_lib.rl.agents import load_agent
from gc_lib.rl.evaluation import play, summarize
from gc_lib.rl.interface import CurriculumRequest, IterationReport, TrainingRequest
from gc_lib.rl.policies import SB3Policy
from gc_lib.rl.rollout import RolloutPool
from gc_lib.rl.scenarios import held_out_scenarios
from gc_lib.rl.training import warm_start_checkpoint, warm_start_source
from gc_lib.system.threads import single_core
from schemas import Curriculum
from schemas.config import RunConfig
from schemas.naming import artifact_key, experiment_name
from schemas.results import (
    EpochRecord,
    FinalTest,
    RunHandle,
    RunManifest,
    RunSummary,
    SearchStats,
    TrainStats,
)
from tasks import registry, tracking
from tasks.renders import render_failures


def _config(handle: RunHandle) -> tuple[RunStore, RunConfig]:
    """The run's store and config, on one core (`gc_lib.system.threads.single_core`)."""
    single_core()
    store = RunStore(handle.run_dir)
    return store, store.read_manifest().config


def _policy(config: RunConfig, store: RunStore, epoch: int) -> SB3Policy:
    """The deterministic policy of a committed epoch."""
    return SB3Policy(load_agent(config.agent, store.epoch_dir(epoch)))


class ResumeMismatch(ValueError):
    """The run directory holds a run with another configuration."""


@task(name="prepare-run", cache_policy=NO_CACHE)
def prepare_run(config: RunConfig, run_dir: str) -> RunHandle:
    """Create the run directory, test set, untrained agent and MLflow run, or resume them."""
    store = RunStore(run_dir)
    if store.exists():
        return _resume(config, store)
    return _create(config, store)


def _resume(config: RunConfig, store: RunStore) -> RunHandle:
    """Reopen a run directory (its config may differ in ``epochs`` only)."""
    manifest = store.read_manifest()
    if manifest.config.model_copy(update={"epochs": config.epochs}) != config:
        raise ResumeMismatch(f"{store.root} holds a run with a different configuration")
    if manifest.config.epochs != config.epochs:
        manifest.config = config
        store.write_manifest(manifest)
    store.verify_checkpoint(manifest.last_epoch)
    tracking.reopen_run(manifest.mlflow_run_id)
    tracking.log_epochs_once(manifest.mlflow_run_id, manifest.epochs, store)
    get_run_logger().info(
        "resuming %s after epoch %d/%d (MLflow run %s)",
        store.root,
        manifest.last_epoch,
        config.epochs,
        manifest.mlflow_run_id,
    )
    return RunHandle(
        run_dir=str(store.root),
        mlflow_run_id=manifest.mlflow_run_id,
        next_epoch=manifest.last_epoch + 1,
    )


def _create(config: RunConfig, store: RunStore) -> RunHandle:
    """A new run: checked first (nothing is written for a config the method cannot run),
    then its held-out sets, its epoch-0 agent(s) and its MLflow run."""
    logger = get_run_logger()
    single_core()
    method = check(config)
    if config.init_from is not None:
        warm_start_source(config)
    store.root.mkdir(parents=True, exist_ok=True)
    store.write_test_set(held_out_scenarios(config.benchmark, config.test_set_size))
    if config.validation_set_size:
        store.write_validation_set(
            held_out_scenarios(config.benchmark, config.validation_set_size, split="validation")
        )
    if config.init_from is not None:
        with_buffer = warm_start_checkpoint(config, store.epoch_dir(0))
        logger.info(
            "warm start from %s (%s)",
            config.init_from,
            "policy, optimisers and replay buffer" if with_buffer else "policy and optimisers",
        )
    else:
        method.initial_checkpoint(config, store.epoch_dir(0))
    run_id = tracking.start_run(config, store.root)
    store.write_manifest(
        RunManifest(
            config=config,
            mlflow_run_id=run_id,
            experiment_name=experiment_name(config.benchmark),
            tracking_uri=tracking.tracking_uri(),
        )
    )
    logger.info("run directory %s, MLflow run %s", store.root, run_id)
    return RunHandle(run_dir=str(store.root), mlflow_run_id=run_id, next_epoch=1)


@task(name="generate-curriculum", retries=1, retry_delay_seconds=2, cache_policy=NO_CACHE)
def generate_curriculum_task(handle: RunHandle, epoch: int) -> SearchStats:
    """GA with the frozen policy of epoch - 1; writes epochs/<epoch>/curriculum.json."""
    logger = get_run_logger()
    store, config = _config(handle)
    policy = _policy(config, store, epoch - 1)
    envs = min(config.rollout_envs, config.ga.population_size)

    def report(it: IterationReport) -> None:
        logger.info(
            "epoch %d/%d · GA iteration %d/%d: %d/%d scenarios failed · curriculum %d/%d",
            epoch,
            config.epochs,
            it.iteration,
            it.max_iterations,
            it.failures,
            it.population,
            it.curriculum,
            it.curriculum_target,
        )

    previous_state = store.read_search_state(epoch - 1)
    previous_curriculum = (
        store.read_curriculum(epoch - 1).scenarios
        if config.ga.seed_population and epoch > 1
        else []
    )
    with RolloutPool(config.benchmark, envs, **env_kwargs(config)) as pool:
        request = CurriculumRequest(
            config,
            epoch,
            policy,
            pool,
            previous_state,
            report,
            checkpoint=store.epoch_dir,
            previous_curriculum=previous_curriculum,
            stochastic_policy=SB3Policy(policy.model, deterministic=False),
        )
        result = get_method(config.method).curriculum(request)
    if result.state is not None:
        store.write_search_state(epoch, result.state)
    curriculum = Curriculum(
        benchmark=config.benchmark,
        epoch=epoch,
        method=config.method,
        genomes=result.genomes,
        realised=result.realised,
    )
    store.write_curriculum(curriculum)
    store.write_ga_stats(epoch, result.stats)
    return result.stats


@task(name="train-epoch", retries=1, retry_delay_seconds=2, cache_policy=NO_CACHE)
def train_task(handle: RunHandle, epoch: int) -> TrainStats:
    """Continue training from epoch - 1's checkpoint on the epoch's schedule."""
    logger = get_run_logger()
    store, config = _config(handle)
    curriculum = store.read_curriculum(epoch)
    source = (
        f"curriculum of {len(curriculum.genomes)}" if curriculum.genomes else "random scenarios"
    )

    def report(done: int, total: int) -> None:
        logger.info(
            "epoch %d/%d · training %d/%d steps (%s)", epoch, config.epochs, done, total, source
        )

    request = TrainingRequest(
        config,
        epoch,
        curriculum.scenarios,
        store.read_search_state(epoch),
        store.epoch_dir,
        store.epoch_dir(epoch),
        report,
    )
    stats = get_method(config.method).train(request)
    store.write_train_stats(epoch, stats)
    return stats


@task(name="evaluate-epoch", retries=1, retry_delay_seconds=2, cache_policy=NO_CACHE)
def evaluate_task(handle: RunHandle, epoch: int) -> EpochRecord:
    """Test- and validation-set evaluation of the epoch's policy; commits the epoch, then logs
    it to MLflow (exactly once, see `tracking.log_epochs_once`)."""
    logger = get_run_logger()
    store, config = _config(handle)
    start = time.perf_counter()
    policy = _policy(config, store, epoch)
    jobs = [(policy, store.read_test_set()), (policy, store.read_validation_set())]
    results, validation_results = play(
        config.benchmark, jobs, env_kwargs(config), config.rollout_envs
    )
    validation = summarize(validation_results) if validation_results else None
    evaluation = summarize(results)
    store.write_test_failures(epoch, [i for i, r in enumerate(results) if r.failed])
    record = store.commit_evaluation(
        epoch, evaluation, validation, eval_seconds=time.perf_counter() - start
    )
    tracking.log_epochs_once(handle.mlflow_run_id, [record], store)
    if config.render_failures and epoch % config.render_every == 0:
        failures = [(i, r) for i, r in enumerate(results) if r.failed][: config.render_failures]
        render_failures(handle.mlflow_run_id, epoch, policy, failures, env_kwargs(config), logger)
    logger.info(
        "epoch %d/%d · test failure rate %.1f%% ± %.1f%% · reward %.1f ± %.1f · %s%s",
        epoch,
        config.epochs,
        100 * evaluation.failure_rate,
        100 * evaluation.failure_rate_stderr,
        evaluation.mean_reward,
        evaluation.reward_stderr,
        ", ".join(f"{k} {v}" for k, v in evaluation.outcomes.items()),
        f" · validation {100 * validation.failure_rate:.1f}%" if validation else "",
    )
    return record


def _example_observations(config: RunConfig, store: RunStore, count: int = 4) -> np.ndarray:
    env = make_env(config.benchmark, **env_kwargs(config))
    observations = [env.reset(options={"genome": g})[0] for g in store.read_test_set()[:count]]
    env.close()
    return np.stack(observations).astype(np.float32)


@task(name="final-test", retries=1, retry_delay_seconds=2, cache_policy=NO_CACHE)
def final_test_task(handle: RunHandle) -> FinalTest | None:
    """Test the final and the validation-selected policies on the final test set (once)."""
    logger = get_run_logger()
    store, config = _config(handle)
    manifest = store.read_manifest()
    if not config.final_test_set_size:
        return None
    selected = manifest.selected_epoch
    if (
        manifest.final_test is not None
        and manifest.final_test.selected_epoch == selected
        and (manifest.final_test.scenarios == config.final_test_set_size)
    ):
        return manifest.final_test
    scenarios = held_out_scenarios(config.benchmark, config.final_test_set_size)
    epochs = list(dict.fromkeys((manifest.last_epoch, selected)))
    jobs = [(_policy(config, store, epoch), scenarios) for epoch in epochs]
    played = play(config.benchmark, jobs, env_kwargs(config), config.rollout_envs)
    evaluated = {epoch: summarize(results) for epoch, results in zip(epochs, played, strict=True)}
    final_test = FinalTest(
        scenarios=len(scenarios),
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


@task(name="finalize-run", retries=1, retry_delay_seconds=2, cache_policy=NO_CACHE)
def finalize_run(handle: RunHandle, register_model: bool = True) -> RunSummary:
    """Log the selected policy (pyfunc, registered), the results table and plot; close the run.

    The selected policy is the epoch `select_epoch` picks on the validation set (the last
    epoch without one).
    """
    logger = get_run_logger()
    store, config = _config(handle)
    manifest = store.read_manifest()
    if register_model and manifest.registered_model is None:
        policy = store.policy_path(manifest.selected_epoch)
        manifest.registered_model = registry.log_policy_model(
            handle.mlflow_run_id,
            policy,
            config,
            _example_observations(config, store),
            manifest.selected_epoch,
        )
        store.write_manifest(manifest)
        logger.info("registered the final policy as %s", manifest.registered_model)
    tracking.log_results(handle.mlflow_run_id, manifest)
    key = f"{config.benchmark}-{config.name}-seed{config.seed}"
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
    manifest = store.rollback(epoch)
    old = manifest.mlflow_run_id
    manifest.mlflow_run_id = tracking.start_run(manifest.config, store.root)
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


__all__ = [
    "ResumeMismatch",
    "evaluate_task",
    "final_test_task",
    "finalize_run",
    "generate_curriculum_task",
    "mark_failed",
    "prepare_run",
    "train_task",
]
