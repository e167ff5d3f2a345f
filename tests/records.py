"""Result records for tests that need committed epochs without training them."""

from __future__ import annotations

from pathlib import Path

from gc_lib.ga.stats import search_stats
from gc_lib.results.run_store import RunStore
from schemas.config import RunConfig
from schemas.results import (
    EpochRecord,
    EvaluationResult,
    FinalTest,
    RunManifest,
    RunSummary,
    TrainStats,
)


def evaluation(
    failure_rate: float = 0.5, reward: float = 0.0, episodes: int = 100, length: float = 100.0
) -> EvaluationResult:
    failures = round(episodes * failure_rate)
    return EvaluationResult(
        episodes=episodes,
        failures=failures,
        failure_rate=failures / episodes,
        failure_rate_stderr=0.0,
        failure_rate_ci_low=0.0,
        failure_rate_ci_high=1.0,
        mean_reward=reward,
        reward_stderr=0.0,
        mean_episode_length=length,
        outcomes={"crashed": failures, "landed": episodes - failures},
        env_steps=round(length * episodes),
    )


def record(
    epoch: int,
    validation: tuple[float, float] | None = None,
    test: float = 0.5,
    train_failures: int = 1,
) -> EpochRecord:
    """Epoch ``epoch``: test failure rate ``test``; ``validation`` = (failure rate, reward)."""
    train = TrainStats(
        steps=10,
        episodes=1,
        failures=train_failures,
        mean_reward=-1.0,
        mean_genetic_distance=0.0,
        total_steps=10 * epoch,
        seconds=0.1,
    )
    return EpochRecord(
        epoch=epoch,
        ga=search_stats(),
        train=train,
        evaluation=evaluation(test),
        validation=None if validation is None else evaluation(*validation),
        eval_seconds=0.1,
        env_steps_total=epoch,
    )


def write_record(root: Path, config: RunConfig, epochs: int | None = None, name: str = "") -> Path:
    """A run record (a manifest) of ``config`` under ``root``: epoch *e* at test failure rate
    0.1 e; with all of the config's epochs (``epochs`` None) finished, final test 0.2."""
    store = RunStore(root / (name or f"{config.name}-seed{config.seed}"))
    store.root.mkdir(parents=True)
    done = config.epochs if epochs is None else epochs
    manifest = RunManifest(config=config, mlflow_run_id="r", experiment_name="e")
    manifest.epochs = [record(e, test=0.1 * e) for e in range(1, done + 1)]
    if done == config.epochs:
        result = evaluation(0.2)
        manifest.final_test = FinalTest(
            scenarios=100, selected_epoch=done, final=result, selected=result
        )
    store.write_manifest(manifest)
    return store.root


def summary(
    label: str,
    seed: int,
    epochs: list[EpochRecord],
    final_test: FinalTest | None = None,
    method: str | None = None,
) -> RunSummary:
    """A run's summary of ``epochs`` (and ``final_test``), with no run directory behind it."""
    return RunSummary(
        benchmark="lunar-lander",
        method=method or label,
        label=label,
        seed=seed,
        run_dir=f"{label}-seed{seed}",
        mlflow_run_id="r",
        experiment_name="e",
        model_uri=None,
        epochs=epochs,
        final_test=final_test,
    )
