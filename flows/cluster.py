"""Where the grid of a comparison runs: Prefect's Dask task runner on a local cluster or an
existing one (``--address``), and what an existing cluster must offer: the servers' endpoints
and credentials handed to its workers (`endpoints`), a shared filesystem for the run
directories (`check_shared_directory`), and servers it can reach (`check_cluster`); a local
cluster runs without Dask's diagnostics (`LOCAL_CLUSTER_SETTINGS`)."""

from __future__ import annotations

import base64
import ipaddress
import json
import os
import secrets
import urllib.error
import urllib.request
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from urllib.parse import urlparse

import dask.config
from prefect import get_client
from prefect_dask import DaskTaskRunner

from schemas.presets import ConfigError
from tasks import tracking
from tasks.tracking_store import is_sqlite

ENDPOINT_KEYS = (
    "PREFECT_API_URL",
    "PREFECT_API_AUTH_STRING",
    "MLFLOW_TRACKING_URI",
    "MLFLOW_TRACKING_USERNAME",
    "MLFLOW_TRACKING_PASSWORD",
)
"""What a worker of an existing cluster needs to report to the servers this process uses."""


def endpoints() -> dict[str, str]:
    """The Prefect and MLflow endpoints and credentials of this process, for the workers."""
    values = {key: os.environ[key] for key in ENDPOINT_KEYS if os.environ.get(key)}
    values["MLFLOW_TRACKING_URI"] = tracking.tracking_uri()
    return values


@contextmanager
def environment(values: Mapping[str, str | None]) -> Iterator[None]:
    """``values`` in this process's environment while the block runs (None: the variable
    removed), and afterwards the environment as it was: a shared Dask worker keeps no server
    credentials of a task after it ends (each variable set back, or removed where it was not
    set)."""
    before = {key: os.environ.get(key) for key in values}
    _set(values)
    try:
        yield
    finally:
        _set(before)


def _set(values: Mapping[str, str | None]) -> None:
    for key, value in values.items():
        if value is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = value


def _scheduler_host(address: str) -> str | None:
    return urlparse(address if "://" in address else f"tcp://{address}").hostname


def _loopback(host: str | None) -> bool:
    if not host or host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


TLS_FILES = ("ca-file", "client.cert", "client.key")
"""The Dask settings (``distributed.comm.tls.*``) a TLS connection to a scheduler needs."""


def _scheme(address: str) -> str:
    return urlparse(address).scheme if "://" in address else "tcp"


def check_tls(address: str) -> None:
    """A scheduler on another machine is reached over TLS with certificates, or refused: its
    workers receive the servers' endpoints and credentials as task arguments, which plain
    ``tcp://`` carries in clear, and Dask authenticates no one by itself. Looks at the
    address string and Dask's configuration only (no connection is tried)."""
    if _scheme(address) != "tls":
        raise ConfigError(
            f"address: {address} is on another machine and would carry the servers' "
            "credentials to its workers in clear; use a tls:// scheduler with certificates "
            "(Dask's distributed.comm.tls.ca-file, client.cert and client.key, e.g. "
            "DASK_DISTRIBUTED__COMM__TLS__CA_FILE) or a cluster on this machine"
        )
    files = {key: dask.config.get(f"distributed.comm.tls.{key}") for key in TLS_FILES}
    missing = [f"distributed.comm.tls.{key}" for key, path in files.items() if not path]
    if missing:
        raise ConfigError(f"address: {address} is TLS, but Dask's {', '.join(missing)} is not set")
    absent = [str(path) for path in files.values() if not Path(str(path)).is_file()]
    if absent:
        raise ConfigError(f"address: TLS file {absent[0]} does not exist")


def check_cluster(address: str | None) -> None:
    """An existing Dask cluster writes to the servers from its workers: `ConfigError` unless
    the tracking URI is a server, for a cluster on other machines unless it is reached over TLS
    (`check_tls`) and neither server is given by a loopback address the workers could not
    reach, and for any unless the MLflow user its tasks would get is not an admin
    (`check_not_admin`)."""
    if address is None:
        return
    if is_sqlite(tracking.tracking_uri()):
        raise ConfigError(
            "address: a Dask cluster's workers need MLFLOW_TRACKING_URI to be a tracking "
            "server, not a SQLite file"
        )
    if not _loopback(_scheduler_host(address)):
        check_tls(address)
        _check_reachable_servers(address)
    check_not_admin(tracking.tracking_uri())


def _check_reachable_servers(address: str) -> None:
    for key in ("MLFLOW_TRACKING_URI", "PREFECT_API_URL"):
        value = tracking.tracking_uri() if key == "MLFLOW_TRACKING_URI" else os.environ.get(key)
        if value is None:
            if key == "PREFECT_API_URL":
                raise ConfigError(
                    f"address: the cluster at {address} is on another machine; set "
                    "PREFECT_API_URL to a Prefect server its workers can reach"
                )
            continue
        if _loopback(urlparse(value).hostname):
            raise ConfigError(
                f"address: the cluster at {address} is on another machine, but {key} is "
                f"{value}, a loopback address its workers cannot reach"
            )


def _sees(path: str) -> bool:
    return Path(path).is_file()


def check_shared_directory(address: str, directory: Path) -> None:
    """Every worker of the cluster at ``address`` must see ``directory`` (where the runs are
    written): `ConfigError` naming the workers that do not."""
    from distributed import Client  # here: only a run on a given scheduler needs it

    marker = directory.absolute() / f".cluster-probe-{secrets.token_hex(8)}"
    marker.write_text("")
    try:
        with Client(address, timeout=60) as client:
            seen = client.run(_sees, str(marker))
    finally:
        marker.unlink(missing_ok=True)
    blind = sorted(worker for worker, ok in seen.items() if not ok)
    if blind or not seen:
        raise ConfigError(
            f"directory: {', '.join(blind) or 'no worker'} of the cluster at {address} cannot "
            f"see {directory.resolve()}; the runs need a filesystem all workers share"
        )


LOCAL_CLUSTER_SETTINGS: Mapping[str, object] = {
    # The statistical profiler samples the stack of every task's thread every 10 ms (for the
    # dashboard's profile page): CPU taken from the run it samples.
    "distributed.worker.profile.enabled": False,
    # Each process's event-loop health tick, every 20 ms by default; 1 s still tells a blocked
    # loop (warned after 3 s) from a busy one.
    "distributed.admin.tick.interval": "1s",
    # Resource sampling for the dashboard (500 ms) and the nannies' memory checks (100 ms).
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "1s",
}
"""Dask settings of a local cluster: diagnostics nobody sees here, which on two cores cost the
runs CPU (measured with ``perf/dask_overhead.py``)."""


@contextmanager
def local_cluster_settings(address: str | None) -> Iterator[None]:
    """`LOCAL_CLUSTER_SETTINGS` for the scheduler, nannies and workers of a local cluster
    started inside (its worker processes get the settings from their nannies); nothing for an
    existing cluster (``address``), whose processes have their own configuration."""
    if address is not None:
        yield
        return
    with dask.config.set(dict(LOCAL_CLUSTER_SETTINGS)):
        yield


def dask_runner(workers: int, address: str | None) -> DaskTaskRunner:
    """An existing Dask scheduler (``address``), or a local cluster of ``workers`` processes
    with one thread each (the runs are single-threaded; processes, not threads, use cores)."""
    if address is not None:
        return DaskTaskRunner(address=address)
    return DaskTaskRunner(
        cluster_kwargs={"n_workers": workers, "threads_per_worker": 1, "processes": True}
    )


@contextmanager
def workers_share_this_api() -> Iterator[None]:
    """Point the local Dask workers (spawned with this process's environment) at this
    process's Prefect API. Without a ``PREFECT_API_URL``, each worker would start an ephemeral
    Prefect server of its own, over the same database, and a worker killed by a signal would
    leave it running."""
    if os.environ.get("PREFECT_API_URL"):
        yield
        return
    with get_client(sync_client=True) as client:
        os.environ["PREFECT_API_URL"] = str(client.api_url).rstrip("/")
    try:
        yield
    finally:
        os.environ.pop("PREFECT_API_URL", None)


def is_local(address: str | None) -> bool:
    """A local cluster (None) or one whose scheduler is on this machine."""
    return address is None or _loopback(_scheduler_host(address))


def check_not_admin(uri: str) -> None:
    """`ConfigError` if this process's MLflow user (``MLFLOW_TRACKING_USERNAME``) is an admin
    of the tracking server at ``uri``: a cluster's tasks receive the credentials they report
    with, and an admin's could make users and change every permission. A server without
    MLflow's basic auth, or one that does not answer, is not refused here."""
    username = os.environ.get("MLFLOW_TRACKING_USERNAME")
    password = os.environ.get("MLFLOW_TRACKING_PASSWORD")
    if not username or not password:
        return
    request = urllib.request.Request(f"{uri.rstrip('/')}/api/2.0/mlflow/users/current")
    token = base64.b64encode(f"{username}:{password}".encode()).decode()
    request.add_header("Authorization", f"Basic {token}")
    try:
        with urllib.request.urlopen(request, timeout=30) as response:
            user = json.loads(response.read().decode()).get("user", {})
    except (urllib.error.URLError, OSError, ValueError):
        return
    if user.get("is_admin"):
        raise ConfigError(
            f"address: MLFLOW_TRACKING_USERNAME {username} is an admin of {uri}, and a "
            "cluster's tasks get the credentials they report with; use a user that is not "
            "(on the stack, its runner: set -a; . .stack/client.env; set +a)"
        )
