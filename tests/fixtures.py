"""Fixtures the flow and task tests share: a real local Prefect server (isolated database) and
a real MLflow store in a temp dir. (Requested by those directories' conftests, so the unit
tests start no server.)"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from prefect.testing.utilities import prefect_test_harness

SLOT_WAIT = {"PREFECT_SERVER_DEPLOYMENTS_CONCURRENCY_SLOT_WAIT_SECONDS": "1"}
"""The server retries a deployment run waiting for a concurrency slot each second (default:
every 30 s, up to which the retrain deployment test's second run would idle after the first
one ended)."""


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
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    monkeypatch.setenv("MLFLOW_TRACKING_URI", uri)
    assert os.environ["MLFLOW_TRACKING_URI"] == uri
    return tmp_path
