"""Where MLflow's tracking store is: ``MLFLOW_TRACKING_URI`` if set, else a SQLite database
``mlflow.db`` in the working directory."""

from __future__ import annotations

import os
from pathlib import Path


def tracking_uri() -> str:
    """``MLFLOW_TRACKING_URI`` if set, else ``sqlite:///<cwd>/mlflow.db``."""
    return os.environ.get("MLFLOW_TRACKING_URI") or f"sqlite:///{Path.cwd() / 'mlflow.db'}"


def is_sqlite(uri: str) -> bool:
    return uri.startswith("sqlite:")
