"""A scheduler on another machine is reached over TLS with certificates, or refused in one
line, from the address string and Dask's configuration alone (no address off this machine is
ever contacted): its workers get the servers' credentials as task arguments."""

from __future__ import annotations

from pathlib import Path

import dask.config
import pytest

from flows.cluster import check_tls
from schemas.presets import ConfigError


@pytest.mark.parametrize("address", ["tcp://10.1.2.3:8786", "10.1.2.3:8786", "ws://host:1"])
def test_a_plain_scheduler_on_another_machine_is_refused(address: str) -> None:
    with pytest.raises(ConfigError) as error:
        check_tls(address)
    assert str(error.value).startswith(
        f"address: {address} is on another machine and would carry the servers' credentials "
        "to its workers in clear; use a tls:// scheduler with certificates"
    )


def test_tls_needs_every_certificate_and_each_file(tmp_path: Path) -> None:
    unset = dask.config.set({"distributed.comm.tls.ca-file": None})
    with unset, pytest.raises(ConfigError, match=r"is TLS, but Dask's distributed\.comm\.tls\.ca"):
        check_tls("tls://10.1.2.3:8786")
    files = {key: tmp_path / key for key in ("ca.pem", "cert.pem", "key.pem")}
    for path in files.values():
        path.write_text("-----BEGIN-----\n")
    settings = {
        "distributed.comm.tls.ca-file": str(files["ca.pem"]),
        "distributed.comm.tls.client.cert": str(files["cert.pem"]),
        "distributed.comm.tls.client.key": str(tmp_path / "missing.pem"),
    }
    with (
        dask.config.set(settings),
        pytest.raises(ConfigError, match=r"TLS file .*missing\.pem does not exist"),
    ):
        check_tls("tls://10.1.2.3:8786")
    settings["distributed.comm.tls.client.key"] = str(files["key.pem"])
    with dask.config.set(settings):
        check_tls("tls://10.1.2.3:8786")  # accepted: nothing is contacted


def test_a_tasks_server_settings_leave_the_worker_with_it(monkeypatch) -> None:
    """`flows.cluster.environment`: what a grid's task sets on a shared worker (the servers'
    endpoints and credentials) is gone after it, also when the run fails; what the worker had
    before is back."""
    import os

    from flows.cluster import environment

    monkeypatch.setenv("PREFECT_API_URL", "http://worker-own:4200/api")
    monkeypatch.delenv("MLFLOW_TRACKING_PASSWORD", raising=False)
    servers = {"PREFECT_API_URL": "http://servers:4200/api", "MLFLOW_TRACKING_PASSWORD": "s3"}
    with pytest.raises(RuntimeError), environment(servers):
        assert os.environ["MLFLOW_TRACKING_PASSWORD"] == "s3"
        raise RuntimeError("the run failed")
    assert os.environ["PREFECT_API_URL"] == "http://worker-own:4200/api"
    assert "MLFLOW_TRACKING_PASSWORD" not in os.environ
