"""Locks that serialise read-modify-write updates of shared MLflow state (the failure
archive, a model's champion alias) between processes on this machine: a file lock per
tracking store and name, released however the holder ends."""

from __future__ import annotations

import fcntl
import hashlib
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from tasks.tracking_store import tracking_uri


@contextmanager
def lock(name: str) -> Iterator[None]:
    """An exclusive lock, per tracking store and ``name``, held while the block runs."""
    key = hashlib.sha256(f"{tracking_uri()}|{name}".encode()).hexdigest()[:16]
    directory = Path(tempfile.gettempdir()) / f"gcurriculum-locks-{os.getuid()}"
    directory.mkdir(mode=0o700, exist_ok=True)
    with (directory / f"{key}.lock").open("ab") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)
