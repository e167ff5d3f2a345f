"""The server stack: up on loopback, a smoke deployment through its worker into the
authenticated MLflow server, unauthenticated requests refused, down with nothing left; and
docker/compose.yaml generated from the same description, with the properties a deployment
needs."""

from __future__ import annotations

import base64
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import urllib.error
import urllib.request
from pathlib import Path

import pytest
import yaml

from flows.stack import COMPOSE_HEADER, SERVICES, Stack, compose_document, initdb_sql
from schemas import metrics as M

ROOT = Path(__file__).resolve().parents[2]
HAS_POSTGRES = bool(list(Path("/usr/lib/postgresql").glob("*/bin/pg_ctl"))) or bool(
    shutil.which("pg_ctl")
)


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def _status(url: str, auth: tuple[str, str] | None = None) -> int:
    request = urllib.request.Request(url)
    if auth is not None:
        token = base64.b64encode(f"{auth[0]}:{auth[1]}".encode()).decode()
        request.add_header("Authorization", f"Basic {token}")
    try:
        with urllib.request.urlopen(request, timeout=60) as response:  # a loaded machine
            return response.status
    except urllib.error.HTTPError as error:
        return error.code


@pytest.mark.skipif(not HAS_POSTGRES, reason="no PostgreSQL server binaries on this machine")
def test_stack_up_run_a_deployment_and_down() -> None:
    # PostgreSQL runs as the user postgres when the tests run as root: a folder it can reach
    tmp_path = Path(tempfile.mkdtemp(prefix="gc-stack-", dir="/tmp"))
    tmp_path.chmod(0o755)
    ports = {"postgres": _free_port(), "prefect": _free_port(), "mlflow": _free_port()}
    stack = Stack(tmp_path / ".stack", ports)
    try:
        values = stack.up(report=lambda line: None)
        env_file = (tmp_path / ".stack" / "stack.env").stat()
        assert env_file.st_mode & 0o777 == 0o600
        assert stack.status() == {"postgres": True, "prefect": True, "mlflow": True, "worker": True}
        listening = subprocess.run(["ss", "-ltn"], capture_output=True, text=True).stdout
        for port in ports.values():
            assert f"127.0.0.1:{port} " in listening and f"0.0.0.0:{port} " not in listening

        mlflow = values["MLFLOW_TRACKING_URI"]
        search = f"{mlflow}/api/2.0/mlflow/experiments/search?max_results=5"
        auth = (values["MLFLOW_TRACKING_USERNAME"], values["MLFLOW_TRACKING_PASSWORD"])
        assert _status(search) == 401  # no credentials: refused
        assert _status(search, (auth[0], "wrong")) == 401
        assert _status(search, auth) == 200

        env = {**os.environ, **values, "PREFECT_HOME": str(tmp_path / "prefect-home")}
        env.pop("MLFLOW_TRACKING_URI_OVERRIDE", None)
        deployed = subprocess.run(
            [sys.executable, "-m", "prefect", "--no-prompt", "deploy", "--name", "train"],
            cwd=ROOT, env=env, capture_output=True, text=True, timeout=300,
        )  # fmt: skip
        assert deployed.returncode == 0, deployed.stdout + deployed.stderr
        script = (
            "import json\n"
            "from prefect.deployments import run_deployment\n"
            "r = run_deployment('train-preset/train', timeout=600, parameters={'preset': "
            f"'smoke', 'overrides': {{'epochs': 1}}, 'runs_root': {str(tmp_path / 'runs')!r}}})\n"
            "print(json.dumps({'state': r.state.name}))\n"
        )
        ran = subprocess.run(
            [sys.executable, "-c", script], cwd=tmp_path, env=env, capture_output=True,
            text=True, timeout=700,
        )  # fmt: skip
        assert ran.returncode == 0, ran.stderr[-2000:]
        assert json.loads(ran.stdout.strip().splitlines()[-1])["state"] == "Completed"

        from mlflow import MlflowClient

        os.environ.update(
            {k: values[k] for k in ("MLFLOW_TRACKING_USERNAME", "MLFLOW_TRACKING_PASSWORD")}
        )
        try:
            client = MlflowClient(mlflow)
            experiment = client.get_experiment_by_name("gcurriculum-lunar-lander")
            (run,) = client.search_runs([experiment.experiment_id])
            assert run.info.status == "FINISHED"
            history = client.get_metric_history(run.info.run_id, M.FAILURE_RATE)
            assert [m.step for m in history] == [1]
            versions = client.search_model_versions("name = 'gcurriculum-lunar-lander-gc'")
            assert [v.run_id for v in versions] == [run.info.run_id]
        finally:
            for key in ("MLFLOW_TRACKING_USERNAME", "MLFLOW_TRACKING_PASSWORD"):
                os.environ.pop(key, None)
    finally:
        stack.down(report=lambda line: None)
    assert stack.status() == {name: False for name in ("postgres", "prefect", "mlflow", "worker")}
    left = subprocess.run(["ps", "-eo", "args"], capture_output=True, text=True).stdout
    assert str(tmp_path) not in left  # no process of the stack is left
    shutil.rmtree(tmp_path, ignore_errors=True)


def test_compose_file_is_generated_from_the_stack_description() -> None:
    text = (ROOT / "docker" / "compose.yaml").read_text()
    expected = COMPOSE_HEADER + yaml.safe_dump(compose_document(), sort_keys=False, width=100)
    assert text == expected, "run `gcurriculum stack compose` after changing flows/stack.py"
    assert (ROOT / "docker" / "initdb.sql").read_text() == initdb_sql()


def test_compose_services_are_healthy_restarting_loopback_and_secret_free() -> None:
    compose = yaml.safe_load((ROOT / "docker" / "compose.yaml").read_text())
    services = compose["services"]
    assert set(services) == {s.name for s in SERVICES}
    for name, service in services.items():
        assert "healthcheck" in service, name
        assert service["restart"] == "unless-stopped", name
        for port in service.get("ports", []):
            assert port.startswith("127.0.0.1:"), (name, port)
        assert service["env_file"] == ["../.stack/stack.env"], name
        for dependency in service.get("depends_on", {}).values():
            assert dependency == {"condition": "service_healthy"}, name
        command = " ".join(map(str, service.get("command", [])))
        assert "pip install" not in command, name  # nothing installed at start
    for service in services.values():  # secrets only by reference to the env file
        for key, value in service.get("environment", {}).items():
            if "PASSWORD" in key or "SECRET" in key:
                assert str(value).startswith("${") and str(value).endswith("}"), key
    images = {s.get("image") for n, s in services.items() if n != "postgres"}
    assert images == {"genetic-curriculum:local"}  # one image: client and server versions match
    assert services["mlflow"]["command"][-1].count("--app-name basic-auth") == 1


def test_dockerfile_runs_as_a_user_and_dockerignore_keeps_state_out() -> None:
    dockerfile = (ROOT / "docker" / "Dockerfile").read_text()
    assert (
        "\nUSER gcurriculum\n" in dockerfile
        and 'pip install --no-cache-dir ".[stack]"' in dockerfile
    )
    ignored = (ROOT / ".dockerignore").read_text().split()
    for path in (".stack/", ".venv/", "runs/", "mlflow.db*", ".git/"):
        assert path in ignored
    assert ".stack/" in (ROOT / ".gitignore").read_text().split()


def test_a_relative_stack_directory_is_made_absolute(tmp_path: Path, monkeypatch) -> None:
    """PostgreSQL resolves its socket directory from its data directory: a relative
    ``.stack`` (the CLI's default) would make it fail to start."""
    monkeypatch.chdir(tmp_path)
    stack = Stack(Path(".stack"))
    assert stack.root == tmp_path / ".stack" and stack.pgdata == tmp_path / ".stack" / "postgres"
