"""Tasks are idempotent under their own retry: an evaluate whose first attempt committed the
epoch and then failed (MLflow or its database away while it logged) is retried by Prefect into
an attempt that finds the epoch committed, logs it if it is not logged, and commits nothing
twice."""

from __future__ import annotations

from pathlib import Path

from mlflow import MlflowClient

from flows.genetic_curriculum import genetic_curriculum
from gc_lib.results.run_store import RunStore
from schemas.presets import build_config
from schemas.results import RunHandle
from tasks.stages import evaluate_task
from tasks.tracking import EPOCH_MARKER


def test_a_retried_evaluate_logs_its_committed_epoch_once(mlflow_store: Path) -> None:
    config = build_config("lunar-lander", "smoke", method="base", overrides={"epochs": 1})
    genetic_curriculum(config, str(mlflow_store / "run"), register_model=False)
    store = RunStore(mlflow_store / "run")
    manifest = store.read_manifest()
    client = MlflowClient(f"sqlite:///{mlflow_store / 'mlflow.db'}")
    experiment = client.get_run(manifest.mlflow_run_id).info.experiment_id
    unlogged = client.create_run(experiment).info.run_id  # the epoch committed, never logged
    handle = RunHandle(run_dir=str(store.root), mlflow_run_id=unlogged, next_epoch=1)
    for _ in range(2):  # the retry, then a second one
        assert evaluate_task(handle, 1) == manifest.epochs[0]
    assert store.read_manifest() == manifest  # committed once, nothing re-evaluated
    history = client.get_metric_history(unlogged, EPOCH_MARKER)
    assert [(m.step, m.value) for m in history] == [(1, manifest.epochs[0].evaluation.failure_rate)]
    original = client.get_metric_history(manifest.mlflow_run_id, EPOCH_MARKER)
    assert [m.step for m in original] == [1]
