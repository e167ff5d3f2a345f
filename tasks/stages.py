"""The Prefect tasks of a training run: prepare, then per epoch generate-curriculum -> train ->
evaluate (which commits the epoch) -> render its failures; the run's end is `tasks.finish`.

Every task takes a `RunHandle` (a path and a run id) and reads what it needs from the run
directory, so a retried task starts from the last state on disk, never from memory.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from prefect import get_run_logger, task
from prefect.cache_policies import NO_CACHE

from gc_lib.benchmarks import make_env
from gc_lib.benchmarks.options import env_kwargs
from gc_lib.methods.registry import check, get_method
from gc_lib.results.curriculum_retest import replays_curricula, retest_of
from gc_lib.results.policy_source import warm_start
from gc_lib.results.run_store import RunStore
from gc_lib.rl.agents import load_agent
from gc_lib.rl.evaluation import play, summarize
from gc_lib.rl.interface import CurriculumRequest, IterationReport, TrainingRequest
from gc_lib.rl.policies import SB3Policy, act
from gc_lib.rl.rollout import EpisodeResult, RolloutPool
from gc_lib.rl.scenarios import held_out_scenarios
from gc_lib.rl.training import check_memory, warm_start_checkpoint
from gc_lib.system.code_version import code_version
from gc_lib.system.host import host_description
from gc_lib.system.threads import single_core
from schemas import Curriculum, Genome
from schemas.config import RunConfig
from schemas.naming import experiment_name
from schemas.results import (
    EpochRecord,
    RunHandle,
    RunManifest,
    SearchStats,
    TrainStats,
)
from tasks import tracking
from tasks.renders import render_failures
from tasks.run_identity import bind


def run_context(handle: RunHandle) -> tuple[RunStore, RunConfig]:
    """The run's store and config, on one core (`gc_lib.system.threads.single_core`)."""
    single_core()
    store = RunStore(handle.run_dir)
    return store, store.read_manifest().config


def epoch_policy(config: RunConfig, store: RunStore, epoch: int) -> SB3Policy:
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
    binding = bind(store, manifest)  # a moved or copied directory: whose MLflow run it is
    manifest = binding.manifest
    if (moved_or_copied := binding.message(store.root)) is not None:
        get_run_logger().info(moved_or_copied)
    versions = _appended(manifest.code_versions, code_version())
    hosts = _appended(manifest.hosts, host_description())
    provenance = (versions, hosts) != (manifest.code_versions, manifest.hosts)
    stale = manifest.final_test is not None and config.epochs > manifest.last_epoch
    if stale:  # extended past the epoch its final test scored: that test is not the run's
        get_run_logger().info(
            "extending %s from epoch %d to %d: its final test is dropped and made again at "
            "the new last epoch (MLflow keeps the old figures)",
            store.root,
            manifest.last_epoch,
            config.epochs,
        )
        manifest.final_test = None
    if provenance or stale or manifest.config.epochs != config.epochs:
        manifest.code_versions, manifest.hosts, manifest.config = versions, hosts, config
        store.write_manifest(manifest)
    store.verify_checkpoint(manifest.last_epoch)
    store.verify_held_out(config.test_set_size, config.validation_set_size)
    tracking.reopen_run(manifest.mlflow_run_id)
    if provenance:
        tracking.tag_provenance(manifest.mlflow_run_id, versions, hosts)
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


def _appended(history: list[str], current: str) -> list[str]:
    """A manifest's code versions or hosts once ``current`` runs it: unchanged when it is the
    last one, else with it appended ('unrecorded' first for a run made before the field)."""
    if history[-1:] == [current]:
        return history
    return [*(history or [tracking.UNRECORDED]), current]


def _create(config: RunConfig, store: RunStore) -> RunHandle:
    """A new run: checked first (nothing is written for a config the method cannot run),
    then its held-out sets, its epoch-0 agent(s) and its MLflow run."""
    logger = get_run_logger()
    single_core()
    method = check(config)
    check_memory(config)
    source = warm_start(config)  # checked against the config before anything is written
    store.root.mkdir(parents=True, exist_ok=True)
    store.write_test_set(held_out_scenarios(config.benchmark, config.test_set_size))
    if config.validation_set_size:
        store.write_validation_set(
            held_out_scenarios(config.benchmark, config.validation_set_size, split="validation")
        )
    if source is not None:
        carried = warm_start_checkpoint(config, Path(source.source), store.epoch_dir(0))
        source = source.model_copy(update={"carried": carried})
        logger.info("warm start from %s (%s)", source.source, carried)
    else:
        method.initial_checkpoint(config, store.epoch_dir(0))
    versions, hosts = [code_version()], [host_description()]
    run_id = tracking.start_run(config, store.root, versions, hosts, source)
    store.write_manifest(
        RunManifest(
            config=config,
            mlflow_run_id=run_id,
            experiment_name=experiment_name(config.benchmark),
            tracking_uri=tracking.tracking_uri(),
            code_versions=versions,
            hosts=hosts,
            warm_start=source,
        )
    )
    logger.info("run directory %s, MLflow run %s", store.root, run_id)
    return RunHandle(run_dir=str(store.root), mlflow_run_id=run_id, next_epoch=1)


@task(name="generate-curriculum", retries=1, retry_delay_seconds=2, cache_policy=NO_CACHE)
def generate_curriculum_task(handle: RunHandle, epoch: int) -> SearchStats:
    """GA with the frozen policy of epoch - 1; writes epochs/<epoch>/curriculum.json."""
    logger = get_run_logger()
    started = time.time()
    store, config = run_context(handle)
    policy = epoch_policy(config, store, epoch - 1)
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
    stats = result.stats.model_copy(update={"started_at_seconds": started})
    store.write_curriculum(curriculum)
    store.write_ga_stats(epoch, stats)
    return stats


@task(name="train-epoch", retries=1, retry_delay_seconds=2, cache_policy=NO_CACHE)
def train_task(handle: RunHandle, epoch: int) -> TrainStats:
    """Continue training from epoch - 1's checkpoint on the epoch's schedule."""
    logger = get_run_logger()
    store, config = run_context(handle)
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
    cpu = time.process_time()
    stats = get_method(config.method).train(request)
    stats = stats.model_copy(update={"cpu_seconds": time.process_time() - cpu})
    store.write_train_stats(epoch, stats)
    return stats


def evaluation_sets(
    config: RunConfig, store: RunStore, epoch: int
) -> list[tuple[int, list[Genome]]]:
    """What epoch ``epoch``'s evaluation plays, in order, as (the epoch whose policy plays,
    scenarios): the test set, the validation set, and for a method that replays its
    curriculum, the curriculum by the policy before training and by the one after."""
    sets = [(epoch, store.read_test_set()), (epoch, store.read_validation_set())]
    curriculum = store.read_curriculum(epoch) if replays_curricula(config.method) else None
    if curriculum is not None and curriculum.scenarios:  # replayed before and after training
        sets += [(epoch - 1, curriculum.scenarios), (epoch, curriculum.scenarios)]
    return sets


def evaluation_rows(handle: RunHandle, epoch: int) -> int:
    """How many episodes epoch ``epoch``'s evaluation plays (its sets end to end)."""
    store, config = run_context(handle)
    return sum(len(scenarios) for _, scenarios in evaluation_sets(config, store, epoch))


@dataclass(frozen=True)
class EvaluationPart:
    """Episodes ``start`` to ``stop`` of an epoch's evaluation (its sets end to end), one list
    per set (empty where the set lies outside), and the seconds they took to play."""

    results: list[list[EpisodeResult]]
    seconds: float

    @staticmethod
    def joined(parts: list[EvaluationPart]) -> EvaluationPart:
        """Consecutive parts as one."""
        sets = zip(*(part.results for part in parts), strict=True)
        return EvaluationPart(
            [[r for piece in pieces for r in piece] for pieces in sets],
            sum(part.seconds for part in parts),
        )


@task(name="evaluation-part", retries=1, retry_delay_seconds=2, cache_policy=NO_CACHE)
def evaluation_part_task(
    handle: RunHandle, epoch: int, start: int = 0, stop: int | None = None
) -> EvaluationPart:
    """Episodes ``start`` to ``stop`` (None: to the end) of epoch ``epoch``'s evaluation,
    played (writes nothing): a lone run splits its last epoch's evaluation over its processes.
    A scenario plays the same in any part (`gc_lib.rl.policies.act`), so the parts joined in
    order are the whole evaluation's results."""
    began = time.perf_counter()
    store, config = run_context(handle)
    sets = evaluation_sets(config, store, epoch)
    policies = {e: epoch_policy(config, store, e) for e in dict.fromkeys(e for e, _ in sets)}
    jobs, offset = [], 0
    for e, scenarios in sets:
        low = max(start - offset, 0)
        high = len(scenarios) if stop is None else max(min(stop - offset, len(scenarios)), 0)
        jobs.append((policies[e], scenarios[low:high]))
        offset += len(scenarios)
    results = play(config.benchmark, jobs, env_kwargs(config), config.rollout_envs)
    return EvaluationPart(results, time.perf_counter() - began)


@task(name="evaluate-epoch", retries=1, retry_delay_seconds=2, cache_policy=NO_CACHE)
def evaluate_task(
    handle: RunHandle, epoch: int, played: list[EvaluationPart] | None = None
) -> EpochRecord:
    """Test- and validation-set evaluation of the epoch's policy; commits the epoch, then logs
    it to MLflow (exactly once, see `tracking.log_epochs_once`). Idempotent under its own
    retry: an attempt that failed after committing the epoch (MLflow or its database away while
    it logged) is followed by one that finds the epoch committed and only logs it. The epoch's
    failure GIFs are `render_task`'s, after it.

    Args:
        handle: the run.
        epoch: the epoch (the next after the last committed).
        played: the whole evaluation played already, in consecutive parts
            (`evaluation_part_task`; its seconds are theirs, added); None: played here.
    """
    logger = get_run_logger()
    store, config = run_context(handle)
    committed = {e.epoch: e for e in store.read_manifest().epochs}.get(epoch)
    if committed is not None:
        logger.info(
            "epoch %d/%d was committed by an attempt before: logging it", epoch, config.epochs
        )
        tracking.log_epochs_once(handle.mlflow_run_id, [committed], store)
        return committed
    start = time.perf_counter()
    whole = EvaluationPart.joined(played or [evaluation_part_task.fn(handle, epoch)])
    results, validation_results, *replays = whole.results
    curriculum = store.read_curriculum(epoch) if replays else None
    retest = None
    if curriculum is not None and replays:
        retest = retest_of(config, curriculum, store.read_train_stats(epoch), *replays)
        store.write_curriculum_retest(retest)
    else:  # none, nor one left by an attempt at this epoch before a rollback
        store.curriculum_retest_path(epoch).unlink(missing_ok=True)
    validation = summarize(validation_results) if validation_results else None
    evaluation = summarize(results)
    store.write_test_failures(epoch, [i for i, r in enumerate(results) if r.failed])
    seconds = time.perf_counter() - start + (whole.seconds if played else 0.0)
    record = store.commit_evaluation(epoch, evaluation, validation, seconds, retest)
    tracking.log_epochs_once(handle.mlflow_run_id, [record], store)
    logger.info(
        "epoch %d/%d · test failure rate %.1f%% ± %.1f%% · reward %.1f ± %.1f · %s%s%s",
        epoch,
        config.epochs,
        100 * evaluation.failure_rate,
        100 * evaluation.failure_rate_stderr,
        evaluation.mean_reward,
        evaluation.reward_stderr,
        ", ".join(f"{k} {v}" for k, v in evaluation.outcomes.items()),
        f" · validation {100 * validation.failure_rate:.1f}%" if validation else "",
        ""
        if record.curriculum_failed_again is None
        else f" · curriculum failed again {100 * record.curriculum_failed_again:.0f}%",
    )
    return record


@task(name="render-failures", retries=1, retry_delay_seconds=2, cache_policy=NO_CACHE)
def render_task(handle: RunHandle, epoch: int) -> int:
    """GIFs of the first ``render_failures`` test scenarios a committed epoch's policy failed
    (on every ``render_every``-th epoch), logged to MLflow; how many. A task of its own, after
    the evaluation: a lone run's main process draws them while its worker evaluates the next
    epoch."""
    store, config = run_context(handle)
    if not config.render_failures or epoch % config.render_every:
        return 0
    failed = store.read_test_failures(epoch)[: config.render_failures]
    if not failed:
        return 0
    test_set = store.read_test_set()
    return render_failures(
        handle.mlflow_run_id,
        epoch,
        epoch_policy(config, store, epoch),
        [(index, test_set[index]) for index in failed],
        env_kwargs(config),
        get_run_logger(),
    )


@task(name="warm-up-worker", cache_policy=NO_CACHE)
def warm_up_task(handle: RunHandle) -> None:
    """A worker's first work for a run: its last committed policy (a new run's epoch-0 agent)
    acts on the first test scenario's first observation, so that the worker's first
    evaluation finds the agent's code loaded and compiled and the benchmark's environment
    module imported (the first agent a fresh process loads took seconds here, later ones a
    tenth of a second). Best effort: a run whose warm-up fails loses nothing but the time."""
    store, config = run_context(handle)
    epoch = handle.next_epoch - 1
    if not store.policy_path(epoch).is_file():
        return
    try:
        policy = epoch_policy(config, store, epoch)
        env = make_env(config.benchmark, **env_kwargs(config))
        observation, _ = env.reset(options={"genome": store.read_test_set()[0]})
        env.close()
        act(policy, np.asarray(observation, dtype=np.float32)[None])
    except Exception as error:  # the evaluation meets it again, and reports it
        get_run_logger().warning("worker warm-up skipped: %s", error)


__all__ = [
    "EvaluationPart",
    "ResumeMismatch",
    "evaluate_task",
    "evaluation_part_task",
    "evaluation_rows",
    "generate_curriculum_task",
    "prepare_run",
    "render_task",
    "train_task",
    "warm_up_task",
]
