"""Locks that serialise read-modify-write updates of shared MLflow state (the failure
archive, a model's champion alias) between every writer of one tracking store.

- **A tracking server with a Prefect server** (``PREFECT_API_URL`` set, as on the stack): a
  Prefect global concurrency limit of one slot, per store and name, held by the Prefect server
  in its database (PostgreSQL on the stack). It is where every writer meets: the host CLI, the
  compose worker and a cluster's tasks all talk to it. A slot is a lease the holder renews, so a
  holder killed by a signal frees it within `LEASE_SECONDS`; a writer waiting for it asks
  again every 0.05-0.3 s (`_acquire`).
- **Otherwise** (the embedded SQLite default, a file store, a server used without a Prefect
  server): a file lock on this machine, in a per-user folder whose owner and mode are checked.

Either way the key is the resolved store (`store_key`): a SQLite file's real path, a server's
scheme, resolved address and port, so that every spelling of one store is one lock. A move
made by hand in MLflow's UI takes no lock; the compare-and-swap inside the lock still sees it
if it came first.
"""

from __future__ import annotations

import fcntl
import hashlib
import ipaddress
import os
import random
import socket
import stat
import tempfile
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import TYPE_CHECKING
from urllib.parse import urlparse
from uuid import UUID

from tasks.tracking_store import tracking_uri

if TYPE_CHECKING:
    from prefect.client.orchestration import SyncPrefectClient

LEASE_SECONDS = 60.0
"""A server-held slot's lease, renewed while the block runs."""
WAIT_SECONDS = 600.0
"""How long a writer waits for the lock before giving up (`TimeoutError`)."""


class LockError(RuntimeError):
    """The lock folder is not this user's alone (one line: the folder and what is wrong)."""


def _address(host: str, port: int) -> str:
    try:
        found = socket.getaddrinfo(host, port, proto=socket.IPPROTO_TCP)[0][4][0]
    except (socket.gaierror, UnicodeError):
        return host
    return "127.0.0.1" if ipaddress.ip_address(found).is_loopback else str(found)


def store_key(uri: str) -> str:
    """One name per tracking store, however its URI is spelled: ``sqlite:`` and file stores by
    their real path, servers by scheme, resolved address (every loopback one the same) and port.

    Args:
        uri: an MLflow tracking URI.
    """
    parsed = urlparse(uri)
    scheme = parsed.scheme.lower()
    if scheme in ("http", "https"):
        port = parsed.port or (443 if scheme == "https" else 80)
        host = _address(parsed.hostname or "", port)
        return f"{scheme}://{host}:{port}{parsed.path.rstrip('/')}"
    if scheme == "sqlite":
        return f"sqlite:{Path(uri.split(':///', 1)[1]).resolve()}"
    return f"file:{Path(parsed.path if scheme == 'file' else uri).resolve()}"


def _lock_name(name: str) -> str:
    return hashlib.sha256(f"{store_key(tracking_uri())}|{name}".encode()).hexdigest()[:16]


def _uses_server(uri: str) -> bool:
    return urlparse(uri).scheme.lower() in ("http", "https") and bool(
        os.environ.get("PREFECT_API_URL")
    )


@contextmanager
def lock(name: str) -> Iterator[None]:
    """An exclusive lock, per tracking store and ``name``, held while the block runs.

    Args:
        name: what the lock guards (a model's alias, a benchmark's archive).
    """
    key = _lock_name(name)
    if _uses_server(tracking_uri()):
        with _server_lock(f"gcurriculum-lock-{key}"):
            yield
        return
    with _file_lock(key):
        yield


@contextmanager
def _server_lock(limit: str) -> Iterator[None]:
    from prefect import get_client  # here: a SQLite-store run never needs Prefect's client
    from prefect.client.schemas.actions import GlobalConcurrencyLimitCreate
    from prefect.exceptions import ObjectAlreadyExists

    with get_client(sync_client=True) as client:
        with suppress(ObjectAlreadyExists):
            client.create_global_concurrency_limit(
                GlobalConcurrencyLimitCreate(name=limit, limit=1)
            )
        lease = _acquire(client, limit)
        stop = threading.Event()
        renewer = threading.Thread(target=_renew, args=(lease, stop), daemon=True)
        renewer.start()
        try:
            yield
        finally:
            stop.set()
            renewer.join()
            client.release_concurrency_slots_with_lease(lease)


def _acquire(client: SyncPrefectClient, limit: str) -> UUID:
    """The lease of the limit's one slot, asked for again every 0.05-0.3 s while another holds
    it. (Prefect's own `concurrency` waits as long as the server's Retry-After says, which the
    server lets grow with every refusal, up to 30 s; the locks here are held for a second or
    two.)"""
    from prefect.exceptions import PrefectHTTPStatusError

    deadline = time.monotonic() + WAIT_SECONDS
    while True:
        try:
            answer = client.increment_concurrency_slots_with_lease(
                [limit], 1, "concurrency", LEASE_SECONDS
            )
            return UUID(answer.json()["lease_id"])
        except PrefectHTTPStatusError as error:
            if error.response.status_code != 423:
                raise
        if time.monotonic() > deadline:
            raise TimeoutError(f"lock: {limit} was held by another writer for {WAIT_SECONDS:.0f} s")
        time.sleep(random.uniform(0.05, 0.3))


def _renew(lease: UUID, stop: threading.Event) -> None:
    from prefect import get_client

    with get_client(sync_client=True) as client:
        while not stop.wait(LEASE_SECONDS / 3):
            client.renew_concurrency_lease(lease, LEASE_SECONDS)


def lock_folder() -> Path:
    """This user's lock folder (made 0700 at first use); `LockError` if it is not a folder,
    is another user's, or others may write to or list it."""
    directory = Path(tempfile.gettempdir()) / f"gcurriculum-locks-{os.getuid()}"
    directory.mkdir(mode=0o700, exist_ok=True)
    found = os.lstat(directory)
    if not stat.S_ISDIR(found.st_mode):
        raise LockError(f"lock: {directory} is not a folder; remove it")
    if found.st_uid != os.getuid():
        raise LockError(f"lock: {directory} belongs to uid {found.st_uid}, not this user")
    if found.st_mode & 0o077:
        raise LockError(
            f"lock: {directory} is mode {stat.S_IMODE(found.st_mode):o}: others may use it; "
            "chmod 700 it"
        )
    return directory


@contextmanager
def _file_lock(key: str) -> Iterator[None]:
    with (lock_folder() / f"{key}.lock").open("ab") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)
