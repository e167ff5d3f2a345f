"""A client of MLflow's tracking store whose SQLite database exists, made by one process at a
time. Light to import (MLflow and the lock alone), for processes that only open the store."""

from __future__ import annotations

import logging

from mlflow import MlflowClient

from tasks.locks import lock
from tasks.tracking_store import is_sqlite, tracking_uri

for _name in ("mlflow.store.db.utils", "alembic", "alembic.runtime.migration"):
    logging.getLogger(_name).setLevel(logging.WARNING)  # a new store's migrations, quietly

_READY: set[str] = set()


def ready_uri() -> str:
    """The tracking URI, a SQLite store created (tables and migrations) first, by one process
    at a time: two processes that open a new SQLite store at once race in MLflow's migrations
    and one fails ("Online migration expected to match one row ... 0 found"), as when two
    ``gcurriculum compare`` on one directory, or two ``train``, start together."""
    uri = tracking_uri()
    if is_sqlite(uri) and uri not in _READY:
        with lock("sqlite-store"):
            MlflowClient(tracking_uri=uri).search_experiments(max_results=1)
        _READY.add(uri)
    return uri


def client() -> MlflowClient:
    """An MLflow client of the tracking store (`ready_uri`)."""
    return MlflowClient(tracking_uri=ready_uri())
