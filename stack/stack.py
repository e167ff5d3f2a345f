"""The stack without Docker: ``gcurriculum stack up | down | status`` in a directory of its own
(``.stack/``, git-ignored).

``up`` generates the credentials into ``stack.env`` (0600) at first use, makes the PostgreSQL
cluster with a role per service, writes MLflow's basic-auth config (0600), then starts the
Prefect server (API auth on) and the MLflow server (basic auth), makes MLflow's runner user
(`stack.users`) and starts a process worker, each with its own secrets in its environment and
none on its command line, every port on 127.0.0.1. A port held by a process the stack did not
start is refused in one line. ``down`` stops what ``up`` started, and only that: a recorded PID
that now names another process is left alone. Clients get ``client.env`` (0600: the servers'
addresses, the Prefect auth string and the runner's credentials, nothing else); point runs
(and the prefect / mlflow CLIs) at the stack with::

    set -a; . .stack/client.env; set +a
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
import urllib.error
import urllib.request
from collections.abc import Callable
from pathlib import Path

from stack import credentials, processes
from stack.postgres import Cluster, PostgresError, ready
from stack.services import (
    AUTH_CACHE_SECONDS,
    DATABASES,
    HOST,
    MLFLOW,
    POSTGRES,
    PREFECT,
    SERVERS,
    SERVICES,
    WORK_POOL,
    WORKER,
    Service,
    auth_config,
)
from stack.users import UserApi, UserApiError, ensure_runner

STARTUP_SECONDS = 180


class StackError(RuntimeError):
    """The stack cannot be brought up or down (one-line message)."""


class Stack:
    """The stack in ``root``. ``ports`` (postgres, prefect, mlflow) apply when the stack is
    first made; they are kept in its env file from then on. ``auth_cache_seconds``: how long
    MLflow keeps a verified password (`stack.services.AUTH_CACHE_SECONDS`)."""

    def __init__(
        self,
        root: Path,
        ports: dict[str, int] | None = None,
        auth_cache_seconds: int = AUTH_CACHE_SECONDS,
    ) -> None:
        self.root = Path(root).absolute()  # the servers run in other directories
        self._ports = dict(ports or {})
        self.auth_cache_seconds = auth_cache_seconds
        self.env_file = self.root / "stack.env"
        self.client_file = self.root / "client.env"
        self.logs = self.root / "logs"
        self.pids = self.root / "pids"
        self.home = self.root / "home"
        self.artifacts = self.root / "mlartifacts"
        self.auth_config_path = self.root / "basic_auth.ini"
        self.cluster_dir = self.root / "postgres"

    # settings ---------------------------------------------------------------------------------
    def credentials(self) -> dict[str, str]:
        """The env file's values, generated at first use; a value a newer version needs is
        added, the others kept."""
        existing = credentials.read_env(self.env_file)
        if existing and "PREFECT_DB_PASSWORD" not in existing:
            raise StackError(
                f"stack: {self.root} was made by an earlier version (one PostgreSQL user for "
                "every database); keep a copy of it, remove it, and run `gcurriculum stack up`"
            )
        values = credentials.generate(existing, self._ports)
        if values != existing:
            self._make_root()
            credentials.write_private(self.env_file, credentials.render_env(values))
        return values

    def write_client_file(self, values: dict[str, str]) -> None:
        """``client.env`` (0600) from the stack's values: what clients source."""
        client = credentials.render_env(credentials.client_values(values))
        if not self.client_file.exists() or self.client_file.read_text() != client:
            credentials.write_private(self.client_file, client)

    def _make_root(self) -> None:
        self.root.mkdir(parents=True, exist_ok=True)
        # as root, PostgreSQL runs as the user postgres and must pass through: traverse only
        self.root.chmod(0o711 if os.geteuid() == 0 else 0o700)
        (self.root / ".gitignore").write_text("*\n")

    def port(self, name: str) -> int:
        key = SERVICES[name].port_key
        assert key is not None
        return int(self.credentials()[key])

    def _placeholders(self, values: dict[str, str]) -> dict[str, object]:
        return {
            "bind": HOST,
            "postgres": HOST,
            "prefect": HOST,
            "mlflow": HOST,
            "postgres_port": self.port("postgres"),
            "prefect_port": self.port("prefect"),
            "mlflow_port": self.port("mlflow"),
            "artifacts": self.artifacts,
            "auth_config": self.auth_config_path,
            "home": self.home,
            **values,
        }

    def service_environment(self, service: Service, values: dict[str, str]) -> dict[str, str]:
        """The environment a service starts with: the base one and its own values only."""
        fill = self._placeholders(values)
        return {
            **credentials.base_environment(),
            **{key: template.format(**fill) for key, template in service.environment.items()},
        }

    def _command(self, service: Service, values: dict[str, str]) -> list[str]:
        fill = self._placeholders(values)
        command = [part.format(**fill) for part in service.command]
        command[0] = str(Path(sys.executable).with_name(command[0]))
        return command

    # processes --------------------------------------------------------------------------------
    def _pid_file(self, service: Service) -> Path:
        return self.pids / f"{service.name}.pid"

    def pid(self, service: Service) -> int | None:
        return processes.recorded_pid(self._pid_file(service))

    def _healthy(self, service: Service) -> bool:
        if service is POSTGRES:
            return ready(self.port("postgres"))
        if service.port_key is None:
            return self.pid(service) is not None
        if self.pid(service) is None:
            return False  # a server on the port that this stack did not start is not ours
        try:
            url = f"http://{HOST}:{self.port(service.name)}{service.health}"
            with urllib.request.urlopen(url, timeout=2) as response:
                return response.status == 200
        except (urllib.error.URLError, OSError):
            return False

    def _check_port(self, service: Service) -> None:
        if service.port_key is None or self.pid(service) is not None:
            return
        if service is POSTGRES and (self.cluster_dir / "postmaster.pid").exists():
            return  # our own cluster, already running
        port = self.port(service.name)
        if processes.port_taken(HOST, port):
            raise StackError(
                f"{service.name}: {HOST}:{port} is in use by a process this stack did not "
                f"start; stop it or set {service.port_key} in {self.env_file}"
            )

    def _spawn(self, service: Service, values: dict[str, str]) -> None:
        if self.pid(service) is not None:
            return
        self._check_port(service)
        processes.spawn(
            self._command(service, values),
            self.service_environment(service, values),
            self.logs / f"{service.name}.log",
            self._pid_file(service),
        )

    def _wait(self, service: Service) -> None:
        deadline = time.monotonic() + STARTUP_SECONDS
        while time.monotonic() < deadline:
            if self._healthy(service):
                return
            if self.pid(service) is None:
                break
            time.sleep(1)
        log = self.logs / f"{service.name}.log"
        raise StackError(f"{service.name}: did not come up within {STARTUP_SECONDS} s; see {log}")

    # commands ----------------------------------------------------------------------------------
    def up(self, report: Callable[[str], None] = print) -> dict[str, str]:
        """Start whatever is not running yet, in dependency order; the env file's values."""
        values = self.credentials()
        self.write_client_file(values)
        for service in SERVICES.values():
            if not self._healthy(service):
                self._check_port(service)
        for folder in (self.logs, self.home, self.artifacts, self.pids):
            folder.mkdir(mode=0o700, parents=True, exist_ok=True)
        cluster = Cluster(self.cluster_dir, self.port("postgres"))
        try:
            cluster.init(values["POSTGRES_USER"], values["POSTGRES_PASSWORD"])
            cluster.start()
            cluster.provision(values["POSTGRES_USER"], values["POSTGRES_PASSWORD"], values)
        except PostgresError as error:
            raise StackError(str(error)) from None
        report(f"postgres  {HOST}:{self.port('postgres')}")
        auth_db = DATABASES["mlflow_auth"]
        database = (
            f"postgresql+psycopg://{auth_db.role}:{values[auth_db.password_key]}@{HOST}:"
            f"{self.port('postgres')}/{auth_db.name}"
        )
        credentials.write_private(
            self.auth_config_path,
            auth_config(
                database,
                values["MLFLOW_ADMIN_USERNAME"],
                values["MLFLOW_ADMIN_PASSWORD"],
                self.auth_cache_seconds,
            ),
        )
        for service in SERVERS:
            self._spawn(service, values)
        for service in SERVERS:
            self._wait(service)
            report(f"{service.name:9s} http://{HOST}:{self.port(service.name)}")
        self._make_runner(values, report)
        pool = subprocess.run(
            [str(Path(sys.executable).with_name("prefect")), "work-pool", "create", WORK_POOL,
             "--type", "process", "--overwrite"],
            env=self.service_environment(WORKER, values), capture_output=True, text=True,
        )  # fmt: skip
        if pool.returncode != 0:
            raise StackError(f"worker: cannot create work pool {WORK_POOL}: {pool.stderr.strip()}")
        self._spawn(WORKER, values)
        self._wait(WORKER)
        report(f"worker    pool {WORK_POOL}")
        return values

    def _make_runner(self, values: dict[str, str], report: Callable[[str], None]) -> None:
        admin = UserApi(
            f"http://{HOST}:{self.port('mlflow')}",
            values["MLFLOW_ADMIN_USERNAME"],
            values["MLFLOW_ADMIN_PASSWORD"],
        )
        try:
            made = ensure_runner(
                admin, values["MLFLOW_RUNNER_USERNAME"], values["MLFLOW_RUNNER_PASSWORD"]
            )
        except UserApiError as error:
            raise StackError(f"mlflow: cannot make the runner user: {error}") from None
        if made:
            report(f"mlflow    runner user {values['MLFLOW_RUNNER_USERNAME']} made")

    def down(self, report: Callable[[str], None] = print) -> None:
        """Stop the worker and the servers, then PostgreSQL: only processes it started."""
        for service in (WORKER, MLFLOW, PREFECT):
            if processes.stop(self._pid_file(service)):
                report(f"stopped {service.name}")
        if self.env_file.exists() and Cluster(self.cluster_dir, self.port("postgres")).stop():
            report("stopped postgres")

    def status(self) -> dict[str, bool]:
        return {name: self._healthy(service) for name, service in SERVICES.items()}
