"""A run directory's MLflow run is the one made for it: a copy resumed or rolled back logs to
an MLflow run of its own and leaves the original's exactly as it was; a moved directory takes
its MLflow run along (`tasks.run_identity`)."""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

from mlflow import MlflowClient

from flows.genetic_curriculum import genetic_curriculum
from gc_lib.results.run_store import RunStore
from schemas import metrics as M
from schemas.presets import build_config
from tests.cli import invoke_cli


def _snapshot(client: MlflowClient, run_id: str) -> dict[str, Any]:
    """Everything MLflow holds of a run: status, times, tags, params, every metric's history."""
    run = client.get_run(run_id)
    histories = {
        key: sorted((m.step, m.value, m.timestamp) for m in client.get_metric_history(run_id, key))
        for key in run.data.metrics
    }
    artifacts = sorted(a.path for a in client.list_artifacts(run_id))
    info = (run.info.status, run.info.start_time, run.info.end_time, run.info.run_name)
    return {
        "info": info,
        "tags": run.data.tags,
        "params": run.data.params,
        "metrics": histories,
        "artifacts": artifacts,
    }


def _steps(client: MlflowClient, run_id: str) -> list[int]:
    return sorted(m.step for m in client.get_metric_history(run_id, M.FAILURE_RATE))


def test_a_copy_gets_its_own_mlflow_run_and_a_move_keeps_it(mlflow_store: Path) -> None:
    db = mlflow_store / "mlflow.db"
    client = MlflowClient(f"sqlite:///{db}")
    config = build_config("lunar-lander", "smoke", method="base", overrides={"epochs": 1})
    genetic_curriculum(config, str(mlflow_store / "run"), register_model=False)
    original = RunStore(mlflow_store / "run").read_manifest().mlflow_run_id
    before = _snapshot(client, original)
    shutil.copytree(mlflow_store / "run", mlflow_store / "copy")

    resumed = invoke_cli("resume", "copy", "--epochs", "2", "--no-register", cwd=mlflow_store)
    assert resumed.returncode == 0, resumed.stderr
    copy = RunStore(mlflow_store / "copy").read_manifest()
    assert copy.mlflow_run_id != original and [r.epoch for r in copy.epochs] == [1, 2]
    own = client.get_run(copy.mlflow_run_id)
    assert own.data.tags["copied_from"] == f"{original} ({(mlflow_store / 'run').resolve()})"
    assert own.data.tags["run_dir"] == str((mlflow_store / "copy").resolve())
    assert _steps(client, copy.mlflow_run_id) == [1, 2]  # epoch 1 copied over, 2 trained
    assert _snapshot(client, original) == before

    # the advice for a damaged copy rolls back the copy's own MLflow run
    rolled = invoke_cli("resume", "copy", "--from-epoch", "1", "--no-register", cwd=mlflow_store)
    assert rolled.returncode == 0, rolled.stderr
    after_rollback = RunStore(mlflow_store / "copy").read_manifest().mlflow_run_id
    assert after_rollback not in (original, copy.mlflow_run_id)
    assert client.get_run(copy.mlflow_run_id).data.tags["rolled_back_to"].startswith(after_rollback)
    assert _snapshot(client, original) == before

    # a move: the directory the run was made for holds no run any more
    (mlflow_store / "run").rename(mlflow_store / "moved")
    moved = invoke_cli("resume", "moved", "--epochs", "2", "--no-register", cwd=mlflow_store)
    assert moved.returncode == 0, moved.stderr
    assert RunStore(mlflow_store / "moved").read_manifest().mlflow_run_id == original
    tags = client.get_run(original).data.tags
    assert tags["run_dir"] == str((mlflow_store / "moved").resolve())
    assert tags["moved_from"] == str((mlflow_store / "run").resolve())
    assert _steps(client, original) == [1, 2]
