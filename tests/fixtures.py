"""Fixtures the flow and task tests share: a real local Prefect server (isolated database) and
a real MLflow store in a temp dir. (Requested by those directories' conftests, so the unit
tests start no server.)"""

from __future__ import annotations

import functools
import os
import shutil
import sqlite3
import tempfile
from contextlib import closing
from pathlib import Path

import pytest
from mlflow import MlflowClient
from prefect.testing.utilities import prefect_test_harness

SLOT_WAIT = {"PREFECT_SERVER_DEPLOYMENTS_CONCURRENCY_SLOT_WAIT_SECONDS": "1"}
"""The server retries a deployment run waiting for a concurrency slot each second (default:
every 30 s, up to which the retrain deployment test's second run would idle after the first
one ended)."""


@functools.cache
def _migrated_store() -> Path:
    """This process's empty, migrated MLflow store (made on first use)."""
    template = Path(tempfile.mkdtemp(prefix="gc-mlflow-template-")) / "mlflow.db"
    MlflowClient(f"sqlite:///{template}").search_experiments()
    return template


def prepared_store(database: Path, cwd: Path) -> Path:
    """An empty MLflow SQLite store at ``database``, its schema already migrated: a copy of
    one this process made on first use. MLflow's migrations take 1.5-3 s a new store here, a
    copy 50 ms, and the suite makes about a hundred stores; how MLflow makes a new store is
    still tested (tests/tasks/test_tracking_store.py, and each process's first store). The
    copy's Default experiment keeps its artifacts where MLflow would have put them, under
    ``cwd/mlruns/0``. An existing store is left alone.

    Args:
        database: the SQLite file to make.
        cwd: the directory the store's user runs in.
    """
    if database.exists():
        return database
    database.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(_migrated_store(), database)
    artifacts = cwd.resolve() / "mlruns" / "0"
    with closing(sqlite3.connect(database)) as connection, connection:
        connection.execute(
            "UPDATE experiments SET artifact_location = ? WHERE experiment_id = 0",
            (str(artifacts),),
        )
    return database


@pytest.fixture(scope="session")
def prefect_server():
    with pytest.MonkeyPatch.context() as patch:
        for name, value in SLOT_WAIT.items():
            patch.setenv(name, value)
        with prefect_test_harness(server_startup_timeout=180):
            yield


@pytest.fixture
def mlflow_store(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """Work in a temp dir with MLflow's SQLite store (and artifacts) inside it."""
    monkeypatch.chdir(tmp_path)
    uri = f"sqlite:///{prepared_store(tmp_path / 'mlflow.db', tmp_path)}"
    monkeypatch.setenv("MLFLOW_TRACKING_URI", uri)
    assert os.environ["MLFLOW_TRACKING_URI"] == uri
    return tmp_path
