"""The server stack, locked down: up on loopback with both APIs refusing requests without
credentials, clients, the worker and a cluster's tasks on a runner user that cannot administer
MLflow, no secret on any process's command line or in a file others can read, one PostgreSQL
role per service; a smoke deployment through its worker; a comparison on a Dask cluster of
separately started scheduler and workers giving the tables of the embedded run, its tasks never
given the admin's password; down stopping only what it started. And docker/compose.yaml,
rendered as compose would, giving every service its own, non-empty secrets."""

from __future__ import annotations

import base64
import contextlib
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path

import dask.config
import pytest
import yaml

from flows.cluster import environment
from gc_lib.system.ports import free_port
from schemas import metrics as M
from stack import Stack, StackError, processes
from stack.compose import COMPOSE_HEADER, compose_document, initdb_script, write_compose_files
from stack.credentials import CLIENT_KEYS, client_values, generate, is_secret, read_env
from stack.processes import recorded_pid
from stack.secret_files import resolved
from stack.services import DATABASES, SERVICES
from stack.users import UserApi, UserApiError, ensure_runner
from tests.cli import invoke_cli
from tests.stack import racer as racer_script

ROOT = Path(__file__).resolve().parents[2]
HAS_POSTGRES = bool(list(Path("/usr/lib/postgresql").glob("*/bin/pg_ctl"))) or bool(
    shutil.which("pg_ctl")
)
needs_postgres = pytest.mark.skipif(not HAS_POSTGRES, reason="no PostgreSQL server binaries")


def _json(url: str, auth: str) -> dict:
    request = urllib.request.Request(url)
    request.add_header("Authorization", f"Basic {base64.b64encode(auth.encode()).decode()}")
    with urllib.request.urlopen(request, timeout=60) as response:
        return json.loads(response.read())


def _status(url: str, auth: str | None = None, data: bytes | None = None) -> int:
    request = urllib.request.Request(url, data=data)
    if data is not None:
        request.add_header("Content-Type", "application/json")
    if auth is not None:
        request.add_header("Authorization", f"Basic {base64.b64encode(auth.encode()).decode()}")
    try:
        with urllib.request.urlopen(request, timeout=60) as response:  # a loaded machine
            return response.status
    except urllib.error.HTTPError as error:
        return error.code


@pytest.fixture(scope="module")
def stack() -> Iterator[tuple[Stack, dict[str, str], Path]]:
    # PostgreSQL runs as the user postgres when the tests run as root: a folder it can reach
    tmp_path = Path(tempfile.mkdtemp(prefix="gc-stack-", dir="/tmp"))
    tmp_path.chmod(0o755)
    ports = {"postgres": free_port(), "prefect": free_port(), "mlflow": free_port()}
    stack = Stack(tmp_path / ".stack", ports)
    try:
        values = stack.up(report=lambda line: None)
        yield stack, values, tmp_path
    finally:
        stack.down(report=lambda line: None)
        assert stack.status() == {name: False for name in SERVICES}
        left = subprocess.run(["ps", "-eo", "args"], capture_output=True, text=True).stdout
        assert str(tmp_path) not in left  # no process of the stack is left
        shutil.rmtree(tmp_path, ignore_errors=True)


def _client_env(stack_: Stack, home: Path) -> dict[str, str]:
    """This process's environment less its servers, and the stack's client.env."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("MLFLOW_", "PREFECT_"))}
    return {**env, **read_env(stack_.client_file), "PREFECT_HOME": str(home)}


@needs_postgres
def test_both_apis_refuse_a_request_without_credentials(stack) -> None:
    stack_, values, _ = stack
    client = client_values(values)
    assert stack_.status() == {name: True for name in SERVICES}
    prefect = client["PREFECT_API_URL"]
    assert _status(f"{prefect}/flow_runs/filter", data=b"{}") == 401
    assert _status(f"{prefect}/flow_runs/filter", "gcurriculum:wrong", b"{}") == 401
    assert _status(f"{prefect}/flow_runs/filter", values["PREFECT_API_AUTH_STRING"], b"{}") == 200
    assert _status(f"{prefect}/health") == 200  # the probe stays open
    mlflow = client["MLFLOW_TRACKING_URI"]
    search = f"{mlflow}/api/2.0/mlflow/experiments/search?max_results=5"
    admin = f"{values['MLFLOW_ADMIN_USERNAME']}:{values['MLFLOW_ADMIN_PASSWORD']}"
    runner = f"{client['MLFLOW_TRACKING_USERNAME']}:{client['MLFLOW_TRACKING_PASSWORD']}"
    assert _status(search) == 401
    assert _status(search, f"{values['MLFLOW_ADMIN_USERNAME']}:wrong") == 401
    assert _status(search, admin) == 200 and _status(search, runner) == 200
    # the runner writes runs and models but administers nothing: no users, no admin rights
    users = f"{mlflow}/api/2.0/mlflow/users"
    make = json.dumps({"username": "intruder", "password": "x" * 12}).encode()
    assert _status(f"{users}/create", runner, make) == 403
    promote = json.dumps({"username": client["MLFLOW_TRACKING_USERNAME"], "is_admin": True})
    request = urllib.request.Request(f"{users}/update-admin", promote.encode(), method="PATCH")
    request.add_header("Content-Type", "application/json")
    request.add_header("Authorization", f"Basic {base64.b64encode(runner.encode()).decode()}")
    with pytest.raises(urllib.error.HTTPError) as refused:
        urllib.request.urlopen(request, timeout=60)
    assert refused.value.code == 403
    current = _json(f"{users}/current", runner)
    assert current["user"] == {
        "id": current["user"]["id"], "is_admin": False,
        "username": "gcurriculum-runner",
    }  # fmt: skip
    listening = subprocess.run(["ss", "-ltn"], capture_output=True, text=True).stdout
    for name in ("postgres", "prefect", "mlflow"):
        port = stack_.port(name)
        assert f"127.0.0.1:{port} " in listening and f"0.0.0.0:{port} " not in listening


@needs_postgres
def test_a_runner_made_on_an_older_stack_is_granted_what_the_admin_made(stack) -> None:
    """An earlier stack's experiments and models were the admin's; a runner made then gets
    MANAGE on them, so runs go on writing there; `stack up` again keeps the runner."""
    _, values, _ = stack
    url = client_values(values)["MLFLOW_TRACKING_URI"]
    admin = UserApi(url, values["MLFLOW_ADMIN_USERNAME"], values["MLFLOW_ADMIN_PASSWORD"])
    made = admin.call("POST", "/api/2.0/mlflow/experiments/create", {"name": "made-by-admin"})
    admin.call("POST", "/api/2.0/mlflow/registered-models/create", {"name": "admins-model"})
    assert ensure_runner(admin, "later-runner", "pw-" + "x" * 20)
    assert not ensure_runner(admin, "later-runner", "pw-" + "y" * 20)  # kept, password set
    later = UserApi(url, "later-runner", "pw-" + "y" * 20)
    run = later.call(
        "POST", "/api/2.0/mlflow/runs/create", {"experiment_id": made["experiment_id"]}
    )
    assert run["run"]["info"]["experiment_id"] == made["experiment_id"]
    later.call(
        "POST", "/api/2.0/mlflow/registered-models/set-tag",
        {"name": "admins-model", "key": "k", "value": "v"},
    )  # fmt: skip
    with pytest.raises(UserApiError, match="HTTP 403"):
        later.call("POST", "/api/2.0/mlflow/users/create", {"username": "u", "password": "p" * 12})


def test_an_earlier_stack_env_keeps_its_admin_password_under_its_new_name() -> None:
    earlier = {
        "STACK_POSTGRES_PORT": "5433",
        "POSTGRES_PASSWORD": "pg",
        "PREFECT_DB_PASSWORD": "db",
        "MLFLOW_TRACKING_USERNAME": "gcurriculum",
        "MLFLOW_TRACKING_PASSWORD": "the-admins",
        "PREFECT_API_URL": "http://127.0.0.1:4200/api",
        "MLFLOW_TRACKING_URI": "http://127.0.0.1:5000",
    }
    values = generate(earlier, {})
    assert values["MLFLOW_ADMIN_PASSWORD"] == "the-admins" and values["POSTGRES_PASSWORD"] == "pg"
    assert not {"MLFLOW_TRACKING_PASSWORD", "PREFECT_API_URL", "MLFLOW_TRACKING_URI"} & set(values)
    assert len(values["MLFLOW_RUNNER_PASSWORD"]) >= 24
    assert client_values(values)["MLFLOW_TRACKING_PASSWORD"] == values["MLFLOW_RUNNER_PASSWORD"]


@needs_postgres
def test_no_secret_is_on_a_command_line_or_in_a_file_others_can_read(stack) -> None:
    stack_, values, _ = stack
    secrets = {v for k, v in values.items() if is_secret(k)}
    secrets |= {v.split(":", 1)[1] for k, v in values.items() if k == "PREFECT_API_AUTH_STRING"}
    assert len(secrets) >= 7
    command_lines = subprocess.run(["ps", "-eo", "args"], capture_output=True, text=True).stdout
    assert str(stack_.root) in command_lines  # the stack's processes are there...
    assert not [s for s in secrets if s in command_lines]  # ...and no secret in their argv
    assert stack_.root.stat().st_mode & 0o077 in (0, 0o011)  # traverse at most
    for path in stack_.root.rglob("*"):
        if path.is_file() and not path.is_relative_to(stack_.cluster_dir):
            text = path.read_bytes()
            if any(s.encode() in text for s in secrets):
                assert path.stat().st_mode & 0o077 == 0, path  # only the owner reads it
    assert (stack_.root / "stack.env").stat().st_mode & 0o777 == 0o600
    # clients get the addresses, Prefect's auth string and the runner's credentials only
    assert stack_.client_file.stat().st_mode & 0o777 == 0o600
    client = read_env(stack_.client_file)
    assert tuple(client) == CLIENT_KEYS
    server_only = {k: v for k, v in values.items() if is_secret(k) and "RUNNER" not in k}
    assert not [k for k, v in server_only.items() if k != "PREFECT_API_AUTH_STRING" and (
        v in stack_.client_file.read_text()
    )]  # fmt: skip
    # each server's environment holds its own secrets only; the worker is the runner
    for service, forbidden in (
        ("prefect", ["MLFLOW_ADMIN_PASSWORD", "MLFLOW_DB_PASSWORD", "POSTGRES_PASSWORD"]),
        ("mlflow", ["PREFECT_API_AUTH_STRING", "PREFECT_DB_PASSWORD", "POSTGRES_PASSWORD"]),
        (
            "worker",
            [
                "POSTGRES_PASSWORD",
                "PREFECT_DB_PASSWORD",
                "MLFLOW_DB_PASSWORD",
                "MLFLOW_ADMIN_PASSWORD",
            ],
        ),
    ):
        pid = recorded_pid(stack_.root / "pids" / f"{service}.pid")
        environ = Path(f"/proc/{pid}/environ").read_bytes().decode(errors="replace")
        assert not [key for key in forbidden if values[key] in environ], service


@needs_postgres
def test_every_service_has_a_role_owning_only_its_database(stack) -> None:
    stack_, values, _ = stack
    psql = str(next(iter(sorted(Path("/usr/lib/postgresql").glob("*/bin/psql"))), "psql"))
    port = str(stack_.port("postgres"))

    def query(user: str, password: str, database: str, sql: str) -> subprocess.CompletedProcess:
        env = {"PATH": os.environ["PATH"], "PGPASSWORD": password}
        return subprocess.run(
            [psql, "-h", "127.0.0.1", "-p", port, "-U", user, "-d", database, "-tAc", sql],
            capture_output=True, text=True, env=env,
        )  # fmt: skip

    owners = query(
        values["POSTGRES_USER"],
        values["POSTGRES_PASSWORD"],
        "postgres",
        "SELECT datname || ':' || pg_get_userbyid(datdba) FROM pg_database ORDER BY datname",
    ).stdout.split()
    for db in DATABASES.values():
        assert f"{db.name}:{db.role}" in owners
        own = query(db.role, values[db.password_key], db.name, "SELECT 1")
        assert own.returncode == 0 and own.stdout.strip() == "1"
        for other in DATABASES.values():
            if other is not db:
                refused = query(db.role, values[db.password_key], other.name, "SELECT 1")
                assert refused.returncode != 0 and "permission denied" in refused.stderr
        superuser = query(db.role, values[db.password_key], db.name, "SHOW is_superuser")
        assert superuser.stdout.strip() == "off"


@contextlib.contextmanager
def _as_client(stack_: Stack) -> Iterator[None]:
    """This process as a client of the stack while the block runs (client.env's Prefect API
    and MLflow endpoint and credentials), as a shell with it sourced: Prefect's and MLflow's
    clients in this process (a process costs 10-15 s of imports here)."""
    from prefect.settings import PREFECT_API_AUTH_STRING, PREFECT_API_URL, temporary_settings

    client = read_env(stack_.client_file)
    servers = {PREFECT_API_URL: client["PREFECT_API_URL"]}
    servers[PREFECT_API_AUTH_STRING] = client["PREFECT_API_AUTH_STRING"]
    mlflow_client = {key: value for key, value in client.items() if key.startswith("MLFLOW_")}
    with temporary_settings(servers), environment(mlflow_client):
        yield


@needs_postgres
def test_a_deployment_runs_through_the_worker_into_the_authenticated_store(stack) -> None:
    """``prefect deploy --name train`` and a run of it with the stack's client credentials,
    as a user's shell with client.env sourced (Prefect's command line and client in this
    process: a process costs 10-15 s of imports here); the stack's worker runs it into the
    authenticated MLflow store."""
    from mlflow import MlflowClient
    from prefect.deployments import run_deployment
    from prefect.testing.cli import invoke_and_assert

    stack_, _, tmp_path = stack
    client = read_env(stack_.client_file)
    with _as_client(stack_):
        invoke_and_assert(["--no-prompt", "deploy", "--name", "train"], temp_dir=str(ROOT))
        parameters = {"preset": "smoke", "overrides": {"epochs": 1}}
        parameters["runs_root"] = str(tmp_path / "runs")
        ran = run_deployment("train-preset/train", timeout=600, parameters=parameters)
        assert ran.state is not None and ran.state.name == "Completed", ran.state
        store = MlflowClient(client["MLFLOW_TRACKING_URI"])
        experiment = store.get_experiment_by_name("gcurriculum-lunar-lander")
        (run,) = store.search_runs([experiment.experiment_id])
        history = store.get_metric_history(run.info.run_id, M.FAILURE_RATE)
        versions = store.search_model_versions("name = 'gcurriculum-lunar-lander-gc'")
    assert run.info.status == "FINISHED" and [m.step for m in history] == [1]
    assert [version.run_id for version in versions] == [run.info.run_id]


@needs_postgres
def test_two_writers_racing_meet_at_a_lock_the_prefect_server_holds(stack) -> None:
    """Two processes each save three archive versions and move the champion one version up at
    a time by compare-and-swap: no version is saved twice or lost, and every step of the
    champion is made exactly once. The locks are the Prefect server's (two global concurrency
    limits), not files on this machine."""
    stack_, _, tmp_path = stack
    env = _client_env(stack_, tmp_path / "race-home")
    env["TMPDIR"] = str(tmp_path / "race-tmp")  # where a file lock would be
    (tmp_path / "race-tmp").mkdir()
    racer = [sys.executable, str(ROOT / "tests" / "stack" / "racer.py")]

    with _as_client(stack_):  # the model the two racers move (in this process)
        racer_script.setup("race-model", 7)
    start = time.time() + 12  # past both racers' imports
    racers = [
        subprocess.Popen(
            [*racer, "race", name, str(first), "3", "race-model", "7", str(start)],
            cwd=tmp_path,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for name, first in (("a", 0), ("b", 3))
    ]
    outputs = [process.communicate(timeout=600) for process in racers]
    assert [process.returncode for process in racers] == [0, 0], outputs[0][1][-2000:]
    moved = [json.loads(out.strip().splitlines()[-1])["moved_from"] for out, _ in outputs]
    assert sorted(moved[0] + moved[1]) == list(range(1, 7))  # each step once, none twice
    with _as_client(stack_):
        found = racer_script.check()
    assert found["version"] == 6 and found["sources"] == ["a"] * 3 + ["b"] * 3
    assert len(found["locks"]) == 2  # the archive's and the model's champion's
    assert not list((tmp_path / "race-tmp").glob("gcurriculum-locks-*"))


def _committed(run_dir: Path) -> int:
    from gc_lib.results.run_store import RunStore

    try:
        return len(RunStore(run_dir).read_manifest().epochs)
    except (OSError, ValueError):
        return 0  # not written yet, or being replaced


def _logged(run_dir: Path, env: dict[str, str]) -> tuple[list[int], str]:
    """`tasks.tracking.logged_epochs` as a client of the stack sees it (``env``'s MLflow
    endpoint and credentials, in this process)."""
    from tasks.tracking import logged_epochs

    with environment({key: value for key, value in env.items() if key.startswith("MLFLOW_")}):
        return logged_epochs(run_dir)


def _kill(stack_: Stack, name: str) -> None:
    """SIGKILL a service and every process of its session (MLflow's server workers), or
    PostgreSQL's postmaster (its backends leave with it)."""
    if name == "postgres":
        pid = int((stack_.cluster_dir / "postmaster.pid").read_text().split()[0])
        os.kill(pid, 9)
    else:
        os.killpg(recorded_pid(stack_.root / "pids" / f"{name}.pid"), 9)


@needs_postgres
def test_a_run_stops_in_one_line_past_its_retries_and_resumed_goes_on_through_each_server_killed(
    stack,
) -> None:
    """A 6-epoch smoke training on the stack, in two acts (docs/faults.md).

    An outage longer than the retries: with MLflow's client retrying nothing
    (MLFLOW_HTTP_REQUEST_MAX_RETRIES=0, such an outage in seconds) and the MLflow server
    SIGKILLed once epoch 1 is committed, the run stops with one line naming the resume
    command. Faults the retries cover: once `stack up` has brought the server back, that
    command resumes the run with the client's default retries while the MLflow server is
    SIGKILLed once the next epoch is committed, PostgreSQL once the one after is and the
    Prefect server once the third is, each brought back by `stack up` 3 s later; the run
    finishes by itself (the MLflow client retries refused connections and the 503 the server
    answers while its database is down; Prefect's client retries its API), and every epoch is
    in MLflow exactly once."""
    stack_, _, tmp_path = stack
    env = {**_client_env(stack_, tmp_path / "faults-home"), "COLUMNS": "200"}
    run_dir = tmp_path / "faults" / "run"
    (tmp_path / "faults").mkdir()
    log = tmp_path / "faults.log"
    no_retries = {**env, "MLFLOW_HTTP_REQUEST_MAX_RETRIES": "0"}
    training = subprocess.Popen(
        [sys.executable, "-m", "gcurriculum", "train", "--preset", "smoke", "--epochs", "6",
         "--run-dir", str(run_dir), "--no-register"],
        env=no_retries, stdout=subprocess.DEVNULL, stderr=log.open("w"),
        start_new_session=True,
    )  # fmt: skip
    try:
        _wait_for_epoch(run_dir, 1, training, log)
        _kill(stack_, "mlflow")
        assert training.wait(timeout=600) == 1, log.read_text()[-3000:]
    finally:
        if training.poll() is None:
            os.killpg(training.pid, 9)
    lines = log.read_text().strip().splitlines()
    assert not [line for line in lines if line.startswith("Traceback")], "\n".join(lines[-40:])
    last = lines[-1]
    assert last.startswith("error: mlflow: ") and last.endswith(
        f"the committed epochs are kept in {run_dir}; continue with `gcurriculum resume {run_dir}`"
    ), last
    stopped_at = _committed(run_dir)
    assert stopped_at in (1, 2)  # epoch 2's commit may come before its logging fails
    stack_.up(report=lambda line: None)
    resumed = _start(
        [sys.executable, "-m", "gcurriculum", "resume", str(run_dir), "--no-register"],
        env, tmp_path / "resumed.log",
    )  # fmt: skip
    try:
        for after, service in enumerate(("mlflow", "postgres", "prefect"), start=1):
            _wait_for_epoch(run_dir, stopped_at + after, resumed, tmp_path / "resumed.log")
            _kill(stack_, service)
            time.sleep(3)
            assert not stack_.status()[service]
            stack_.up(report=lambda line: None)
        assert resumed.wait(timeout=900) == 0, (tmp_path / "resumed.log").read_text()[-3000:]
    finally:
        if resumed.poll() is None:
            os.killpg(resumed.pid, 9)
    assert _logged(run_dir, env) == ([1, 2, 3, 4, 5, 6], "FINISHED")


def _wait_for_epoch(run_dir: Path, epoch: int, process: subprocess.Popen, log: Path) -> None:
    """Until ``process``'s run has committed ``epoch`` (it must still be running then)."""
    deadline = time.monotonic() + 600
    while _committed(run_dir) < epoch and process.poll() is None:
        assert time.monotonic() < deadline, log.read_text()[-3000:]
        time.sleep(0.2)
    assert process.poll() is None, log.read_text()[-3000:]


def _start(command: list[str], env: dict[str, str], log: Path) -> subprocess.Popen:
    return subprocess.Popen(
        command, env=env, stdout=log.open("w"), stderr=subprocess.STDOUT, start_new_session=True
    )


class _KillAsCommitted(threading.Thread):
    """Kill the stack's services one by one as the runs under ``grid`` commit epochs: the
    ``k``-th of ``services`` once the grid's runs have committed ``k`` epochs in all, each
    brought back with `stack up` 3 s later (``killed``: which were killed, in order, and
    ``killed_at`` when; ``error``: what failed)."""

    def __init__(self, stack_: Stack, services: tuple[str, ...], grid: Path) -> None:
        super().__init__(daemon=True)
        self.stack, self.services, self.grid = stack_, services, grid
        self.killed: list[str] = []
        self.killed_at: list[float] = []
        self.error: BaseException | None = None

    def run(self) -> None:
        try:
            deadline = time.monotonic() + 600
            for count, service in enumerate(self.services, start=1):
                while sum(_committed(m.parent) for m in self.grid.glob("*/manifest.json")) < count:
                    if time.monotonic() > deadline:
                        return
                    time.sleep(0.2)
                _kill(self.stack, service)
                self.killed.append(service)
                self.killed_at.append(time.monotonic())
                time.sleep(3)
                self.stack.up(report=lambda line: None)
        except BaseException as error:  # reported by the test
            self.error = error


@needs_postgres
def test_compare_on_a_dask_cluster_of_separate_processes_gives_the_embedded_tables(
    stack, prefect_server, mlflow_store: Path
) -> None:
    """``dask scheduler`` and two ``dask worker`` processes started on their own, the way a
    user's cluster runs; the runs report to the stack's servers with the endpoints and
    credentials the flow hands them (the runner's: an admin is refused), go on through the
    MLflow server, PostgreSQL and the Prefect server each killed mid-grid (once the grid has
    committed one, two and three of its four epochs) and brought back, and give the tables of
    the same grid trained embedded (in this process, on the test's Prefect server and a SQLite
    store). A worker that cannot see the run directory is refused."""
    stack_, values, tmp_path = stack
    env = _client_env(stack_, tmp_path / "client-home")
    env["GCURRICULUM_PIN_CPU"] = "0"
    workers_env = {k: v for k, v in env.items() if not k.startswith(("MLFLOW_", "PREFECT_"))}
    workers_env["PYTHONPATH"] = str(ROOT)  # for tests.stack.task_arguments
    scheduler_port = free_port()
    address = f"tcp://127.0.0.1:{scheduler_port}"
    dask = [str(Path(sys.executable).with_name("dask"))]
    logs = tmp_path / "dask-logs"
    logs.mkdir()
    processes = [
        _start(
            [
                *dask,
                "scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                str(scheduler_port),
                "--no-dashboard",
            ],
            workers_env,
            logs / "scheduler.log",
        )
    ]
    try:
        for i in range(2):
            processes.append(
                _start(
                    [
                        *dask,
                        "worker",
                        address,
                        "--nthreads",
                        "1",
                        "--nworkers",
                        "1",
                        "--no-dashboard",
                        "--name",
                        f"w{i}",
                    ],
                    workers_env,
                    logs / f"w{i}.log",
                )
            )
        spec = tmp_path / "grid.toml"
        spec.write_text(
            'benchmark = "lunar-lander"\npreset = "smoke"\nmethods = ["base", "gc"]\n'
            "[overrides]\nepochs = 2\n"
        )
        _wait_for_workers(address, 2)
        _record_task_arguments(address)
        # the stack's admin is refused in one line: a cluster's tasks get the credentials
        # (this and the blind worker's refusal below in this process: either comes before
        # any run, and a process costs 10-15 s of imports)
        runner_env = {key: env[key] for key in env if key.startswith("MLFLOW_")}
        as_admin = {
            **runner_env,
            "MLFLOW_TRACKING_USERNAME": values["MLFLOW_ADMIN_USERNAME"],
            "MLFLOW_TRACKING_PASSWORD": values["MLFLOW_ADMIN_PASSWORD"],
        }
        admin = invoke_cli(
            "compare", "--spec", str(spec), "--dir", "as-admin", "--address", address,
            cwd=tmp_path, env=as_admin,
        )  # fmt: skip
        assert admin.returncode == 2 and admin.stderr.strip().startswith(
            "error: address: MLFLOW_TRACKING_USERNAME gcurriculum is an admin of"
        ), admin.stderr[-2000:]
        assert not (tmp_path / "as-admin").exists()
        # each server SIGKILLed as the grid commits its epochs, back 3 s later
        services = ("mlflow", "postgres", "prefect")
        killer = _KillAsCommitted(stack_, services, tmp_path / "on-cluster")
        killer.start()
        cluster = _compare(
            ["--spec", str(spec), "--dir", "on-cluster", "--address", address], env, tmp_path
        )
        ended = time.monotonic()
        killer.join(timeout=300)
        assert killer.killed == list(services) and killer.error is None, killer.error
        assert max(killer.killed_at) < ended  # every kill while the grid still ran
        assert cluster.returncode == 0, cluster.stderr[-3000:]
        assert _worker_secrets(address) == {}  # the tasks' credentials left with them
        given = _task_arguments(address)
        runner = env["MLFLOW_TRACKING_PASSWORD"].encode()
        assert sum(runner in spec_ for spec_ in given) == 2  # the two runs got the runner's...
        assert not [s for s in given if values["MLFLOW_ADMIN_PASSWORD"].encode() in s]  # ...only
        embedded = invoke_cli(
            "compare", "--spec", str(spec), "--dir", "embedded", "--workers", "1",
            cwd=mlflow_store, tracking=mlflow_store / "mlflow.db",
        )  # fmt: skip
        assert embedded.returncode == 0, embedded.stderr[-3000:]
        assert _tables(tmp_path / "on-cluster") == _tables(mlflow_store / "embedded")

        if os.geteuid() != 0:
            return  # a mount namespace of one's own needs root
        # a worker in a mount namespace of its own, where the run directory is not there
        blind_dir = tmp_path / "blind"
        blind_dir.mkdir()
        processes.append(
            _start(
                [
                    "unshare",
                    "-m",
                    "sh",
                    "-c",
                    f"mount -t tmpfs none {blind_dir} && exec "
                    + " ".join(
                        [
                            *dask,
                            "worker",
                            address,
                            "--nthreads",
                            "1",
                            "--no-dashboard",
                            "--name",
                            "blind",
                        ]
                    ),
                ],
                workers_env,
                logs / "blind.log",
            )
        )
        _wait_for_workers(address, 3)
        refused = invoke_cli(
            "compare", "--spec", str(spec), "--dir", str(blind_dir / "grid"), "--address",
            address, cwd=tmp_path, env=runner_env,
        )  # fmt: skip
        assert refused.returncode != 0
        assert "cannot see" in refused.stderr and "a filesystem all workers share" in refused.stderr
    finally:
        for process in processes:
            os.killpg(process.pid, 15)
        for process in processes:
            process.wait(timeout=60)


def _compare(args: list[str], env: dict[str, str], cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "gcurriculum", "compare", *args],
        cwd=cwd, env=env, capture_output=True, text=True, timeout=1200,
    )  # fmt: skip


def _wait_for_workers(address: str, count: int) -> None:
    from distributed import Client

    with Client(address, timeout=60) as client:
        client.wait_for_workers(count, timeout=120)


def _record_task_arguments(address: str) -> None:
    from distributed import Client

    from tests.stack.task_arguments import TaskArguments

    with Client(address, timeout=60) as client:
        client.register_plugin(TaskArguments())


def _task_arguments(address: str) -> list[bytes]:
    """What every task the cluster's workers ran was given (pickled run specs)."""
    from distributed import Client

    from tests.stack.task_arguments import given

    with Client(address, timeout=60) as client:
        found = client.run(given)
    return [spec for specs in found.values() for spec in specs]


def _worker_secrets(address: str) -> dict[str, dict[str, str]]:
    """Per worker, which of the endpoints and credentials a grid hands its tasks
    (`flows.cluster.ENDPOINT_KEYS`) its environment still holds (the workers start without)."""
    from distributed import Client

    from flows.cluster import ENDPOINT_KEYS

    def held() -> dict[str, str]:
        return {key: os.environ[key] for key in ENDPOINT_KEYS if key in os.environ}

    with Client(address, timeout=60) as client:
        found = client.run(held)
    return {worker: values for worker, values in found.items() if values}


def _tables(directory: Path) -> str:
    """The comparison's tables (results.md names no run directory or MLflow run)."""
    return (directory / "results.md").read_text()


def test_a_cluster_on_another_machine_without_tls_or_with_loopback_servers_is_refused(
    tmp_path,
) -> None:
    """Refused from the address and the settings alone: 10.1.2.3 is never contacted. (In this
    process: each refusal comes before any run or server is touched; Dask's TLS settings as
    `dask.config.set` gives them, which is what Dask makes of its DASK_* variables.)"""
    env = {
        "MLFLOW_TRACKING_URI": "http://127.0.0.1:5000",
        "PREFECT_API_URL": "http://127.0.0.1:4200/api",
    }
    for name in ("ca.pem", "cert.pem", "key.pem"):
        (tmp_path / name).write_text("-----BEGIN-----\n")
    tls = {
        "distributed.comm.tls.ca-file": str(tmp_path / "ca.pem"),
        "distributed.comm.tls.client.cert": str(tmp_path / "cert.pem"),
        "distributed.comm.tls.client.key": str(tmp_path / "key.pem"),
    }
    for address, settings, message in (
        (
            "tcp://10.1.2.3:8786",
            {},
            "error: address: tcp://10.1.2.3:8786 is on another machine "
            "and would carry the servers' credentials to its workers in clear",
        ),
        (
            "tls://10.1.2.3:8786",
            tls,
            "error: address: the cluster at tls://10.1.2.3:8786 is on "
            "another machine, but MLFLOW_TRACKING_URI is http://127.0.0.1:5000, a loopback address",
        ),
    ):
        with dask.config.set(settings):
            result = invoke_cli("compare", "--address", address, cwd=tmp_path, env=env)
        assert result.returncode == 2, result.stderr
        assert result.stderr.strip().startswith(message), result.stderr


def test_up_refuses_a_port_held_by_another_process_and_down_leaves_strangers_alone(
    tmp_path: Path,
) -> None:
    with socket.socket() as holder:
        holder.bind(("127.0.0.1", 0))
        holder.listen()
        port = holder.getsockname()[1]
        stack = Stack(tmp_path / ".stack", {"postgres": free_port(), "prefect": port})
        with pytest.raises(StackError, match=rf"^prefect: 127.0.0.1:{port} is in use by a process"):
            stack.up(report=lambda line: None)
    # a pid file whose PID now names another process (its start time differs)
    stranger = subprocess.Popen(["sleep", "60"], start_new_session=True)
    try:
        time.sleep(0.2)
        pids = tmp_path / ".stack" / "pids"
        pids.mkdir(parents=True, exist_ok=True)
        (pids / "worker.pid").write_text(f"{stranger.pid} 1\n")
        stack.down(report=lambda line: None)
        assert stranger.poll() is None  # not signalled
    finally:
        stranger.kill()


def test_a_stopped_service_whose_parent_has_not_reaped_it_counts_as_stopped(tmp_path: Path) -> None:
    """A service that exits on SIGTERM but stays a zombie (its parent, here this test, has not
    waited for it) is stopped at once, not after the whole grace period."""
    pid_file = tmp_path / "pids" / "sleeper.pid"
    pid = processes.spawn(["sleep", "60"], dict(os.environ), tmp_path / "sleeper.log", pid_file)
    assert recorded_pid(pid_file) == pid
    started = time.monotonic()
    assert processes.stop(pid_file, grace=30.0)
    assert time.monotonic() - started < 5.0
    assert Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] == "Z"
    assert recorded_pid(pid_file) is None and not pid_file.exists()
    os.waitpid(pid, 0)


def test_compose_file_is_generated_from_the_stack_description() -> None:
    text = (ROOT / "docker" / "compose.yaml").read_text()
    expected = COMPOSE_HEADER + yaml.safe_dump(compose_document(), sort_keys=False, width=100)
    assert text == expected, "run `gcurriculum stack compose` after changing stack/"
    assert (ROOT / "docker" / "initdb.sh").read_text() == initdb_script()


def _interpolate(value: str) -> str:
    """Compose's interpolation of one value with an empty shell and no ``--env-file``: ``$$`` is
    a dollar, ``${X}`` / ``$X`` become empty (how a blank password happens)."""
    import re

    value = value.replace("$$", "\0")
    value = re.sub(r"\$\{[^}]*\}|\$[A-Za-z_]\w*", "", value)
    return value.replace("\0", "$")


def test_compose_gives_each_service_its_own_secrets_as_files_never_in_its_environment(
    tmp_path: Path,
) -> None:
    """The documented command (`stack init`, then compose with no --env-file and an empty
    shell), rendered as compose would: no secret is in a service's environment (what `docker
    inspect` shows), each is a compose secret of that service alone, mounted where its
    ``X_FILE`` says; read from those files (as `stack exec` and PostgreSQL's image do), every
    service's secrets are set and its own."""
    values = Stack(tmp_path / ".stack").credentials()
    compose_dir = tmp_path / ".stack" / "compose"
    write_compose_files(values, compose_dir)
    compose = yaml.safe_load((ROOT / "docker" / "compose.yaml").read_text())
    secret_values = {v for k, v in values.items() if is_secret(k)}
    rendered: dict[str, dict[str, str]] = {}
    for name, service in compose["services"].items():
        (env_file,) = service["env_file"]
        assert env_file == f"../.stack/compose/{name}.env"
        path = compose_dir / f"{name}.env"
        assert path.stat().st_mode & 0o777 == 0o600
        assert not [v for v in secret_values if v in path.read_text()], name  # no secret
        environment = {**read_env(path)}
        for key, value in service.get("environment", {}).items():
            environment[key] = _interpolate(str(value))
        for part in [*service.get("command", []), *service.get("entrypoint", [])]:
            assert "${" not in str(part)
        # each X_FILE names a secret of this service's, mounted under /run/secrets
        mounted = {}
        for key, value in environment.items():
            if key.endswith("_FILE"):
                secret = value.removeprefix("/run/secrets/")
                assert secret in service["secrets"], (name, key)
                source = compose["secrets"][secret]["file"]
                assert source == f"../.stack/compose/secrets/{secret}"
                host = compose_dir / "secrets" / secret
                assert host.stat().st_mode & 0o777 == 0o600
                mounted[key] = str(host)
        assert mounted, name  # every service has secrets
        rendered[name] = resolved({**environment, **mounted}, str(compose_dir / "secrets"))
    owners = [s for service in compose["services"].values() for s in service["secrets"]]
    assert sorted(owners) == sorted(compose["secrets"])  # each secret goes to one service
    for name, environment in rendered.items():
        secrets = {k: v for k, v in environment.items() if is_secret(k)}
        assert secrets and all(secrets.values()), name  # none blank
    assert rendered["postgres"]["POSTGRES_PASSWORD"] == values["POSTGRES_PASSWORD"]
    assert "POSTGRES_PASSWORD" not in rendered["prefect"] | rendered["mlflow"] | rendered["worker"]
    assert "MLFLOW_TRACKING_PASSWORD" not in rendered["prefect"]
    assert "PREFECT_DB_PASSWORD" not in rendered["worker"]
    # the worker writes as the runner; only the MLflow container, which makes it, has the admin
    assert rendered["worker"]["MLFLOW_TRACKING_PASSWORD"] == values["MLFLOW_RUNNER_PASSWORD"]
    holders = [n for n, e in rendered.items() if values["MLFLOW_ADMIN_PASSWORD"] in e.values()]
    assert holders == ["mlflow"]
    assert "gcurriculum stack runner-user" in compose["services"]["mlflow"]["command"][-1]
    assert (
        values["PREFECT_DB_PASSWORD"] in rendered["prefect"]["PREFECT_API_DATABASE_CONNECTION_URL"]
    )
    assert rendered["mlflow"]["MLFLOW_SERVER_ENABLE_JOB_EXECUTION"] == "false"
    for name, service in compose["services"].items():
        assert "healthcheck" in service and service["restart"] == "unless-stopped", name
        for port in service.get("ports", []):
            assert port.startswith("127.0.0.1:"), (name, port)
        if name != "postgres":  # this project's image: secrets read as root, then its user
            assert service["user"] == "root"
            entry = ["gcurriculum", "stack", "exec", "--user", "gcurriculum", "--"]
            assert service["command"][:6] == entry, name


def test_postgres_entry_exports_the_role_passwords_initdb_reads_from_their_files(
    tmp_path: Path,
) -> None:
    """PostgreSQL's entry command, run by a real shell as compose hands it over (``$$`` a
    dollar) with the image's own entry replaced by ``env``: docker/initdb.sh's role passwords
    come from their files; the superuser's file is left to the image, which reads it."""
    values = Stack(tmp_path / ".stack").credentials()
    compose_dir = tmp_path / ".stack" / "compose"
    write_compose_files(values, compose_dir)
    compose = yaml.safe_load((ROOT / "docker" / "compose.yaml").read_text())
    shell, flag, script = compose["services"]["postgres"]["entrypoint"]
    assert script.endswith(" && exec docker-entrypoint.sh postgres")
    script = script.replace("$$", "$").replace("docker-entrypoint.sh postgres", "env")
    environment = read_env(compose_dir / "postgres.env")
    secrets = str(compose_dir / "secrets")
    environment = {k: v.replace("/run/secrets", secrets) for k, v in environment.items()}
    ran = subprocess.run(
        [shell, flag, script], env=environment, capture_output=True, text=True, check=True
    )
    exported = dict(line.split("=", 1) for line in ran.stdout.splitlines() if "=" in line)
    for db in DATABASES.values():
        assert exported[db.password_key] == values[db.password_key]
        assert f"{db.password_key}_FILE" not in exported
    assert (
        Path(exported["POSTGRES_PASSWORD_FILE"]).read_text().strip() == values["POSTGRES_PASSWORD"]
    )
    assert "POSTGRES_PASSWORD" not in exported
    assert "$PREFECT_DB_PASSWORD" in initdb_script()


def _stack_exec(*args: str, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "gcurriculum", "stack", "exec", *args],
        env=env, capture_output=True, text=True, timeout=120,
    )  # fmt: skip


def test_stack_exec_reads_the_secret_files_then_gives_up_root(tmp_path: Path) -> None:
    """`gcurriculum stack exec`, as this project's containers start: X from X_FILE for files
    in the secrets folder only, the file unreadable once root is given up; a clash or an
    unreadable file is one line, exit 2, and nothing runs."""
    # a folder any user may enter (pytest's are its owner's alone): the file's mode decides
    folder = Path(tempfile.mkdtemp(prefix="gc-secrets-", dir="/tmp"))
    folder.chmod(0o755)
    secrets = folder / "secrets"
    secrets.mkdir(mode=0o755)
    (secrets / "token").write_text("s3cret\n")
    (secrets / "token").chmod(0o600)
    other = tmp_path / "ca.pem"
    base = {k: v for k, v in os.environ.items() if not k.endswith("_FILE")}
    env = {**base, "TOKEN_FILE": str(secrets / "token"), "CA_FILE": str(other)}
    show = (
        'id -u; printf "%s\\n" "$TOKEN" "${TOKEN_FILE-unset}" "$CA_FILE"; '
        f"[ -r {secrets / 'token'} ] && echo readable || echo unreadable"
    )
    user = ["--user", "nobody"] if os.geteuid() == 0 else []
    touch = ["touch", str(tmp_path / "ran")]  # what a refused command would leave
    try:
        ran = _stack_exec("--secrets-dir", str(secrets), *user, "--", "sh", "-c", show, env=env)
        clash = _stack_exec("--secrets-dir", str(secrets), "--", *touch, env={**env, "TOKEN": "x"})
    finally:
        shutil.rmtree(folder)
    assert ran.returncode == 0, ran.stderr
    uid, token, token_file, ca, readable = ran.stdout.split()
    assert (token, token_file, ca) == ("s3cret", "unset", str(other))  # CA_FILE: not a secret
    if user:  # root gave itself up: the secret's file is the host's 0600, root's alone
        assert (uid, readable) == ("65534", "unreadable")
    assert (clash.returncode, clash.stderr.strip()) == (
        2,
        "error: TOKEN_FILE: TOKEN is set too; give one of them",
    )
    missing = {**base, "GONE_FILE": str(secrets / "gone")}
    gone = _stack_exec("--secrets-dir", str(secrets), "--", *touch, env=missing)
    assert gone.returncode == 2
    assert gone.stderr.strip() == (
        f"error: GONE_FILE: cannot read {secrets / 'gone'} (No such file or directory)"
    )
    assert not (tmp_path / "ran").exists()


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


def test_secret_files_are_never_readable_by_others_not_even_briefly(tmp_path: Path) -> None:
    """The env file is created 0600 (under a 0077 umask), not written and chmod-ed after."""
    from stack.credentials import write_private

    old = os.umask(0o000)  # the most permissive umask a user could have
    try:
        write_private(tmp_path / "secret.env", "X=1\n")
    finally:
        os.umask(old)
    assert (tmp_path / "secret.env").stat().st_mode & 0o777 == 0o600
    assert not list(tmp_path.glob(".secret.env.*"))  # no temporary left behind


def test_a_crashed_writes_temporary_file_is_replaced_not_fatal(tmp_path: Path) -> None:
    """A container restarts as PID 1 every time: the temporary file a crash left under its
    name must not stop the next write (it raised FileExistsError at every restart)."""
    from stack.credentials import write_private

    stale = tmp_path / f".secret.env.{os.getpid()}.tmp"
    stale.write_text("HALF=")
    stale.chmod(0o644)
    write_private(tmp_path / "secret.env", "X=1\n")
    assert (tmp_path / "secret.env").read_text() == "X=1\n"
    assert (tmp_path / "secret.env").stat().st_mode & 0o777 == 0o600
    assert not stale.exists()


def test_a_relative_stack_directory_is_made_absolute(tmp_path: Path, monkeypatch) -> None:
    """PostgreSQL resolves its socket directory from its data directory: a relative
    ``.stack`` (the CLI's default) would make it fail to start."""
    monkeypatch.chdir(tmp_path)
    stack = Stack(Path(".stack"))
    assert (
        stack.root == tmp_path / ".stack" and stack.cluster_dir == tmp_path / ".stack" / "postgres"
    )
