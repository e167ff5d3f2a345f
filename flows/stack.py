"""The server stack without Docker: PostgreSQL, the Prefect server and the MLflow tracking
server on it (basic auth), and a process worker — the topology of ``docker/compose.yaml``,
which is generated from the same description (`SERVICES`, `compose_document`).

``gcurriculum stack up`` creates ``.stack/`` (git-ignored) on first use: credentials generated
into ``.stack/stack.env``, a PostgreSQL cluster with one database per server, MLflow's
basic-auth config, logs and pid files. Every port is bound to 127.0.0.1. ``stack down`` stops
what ``up`` started, ``stack status`` says what runs. Point runs at the stack with::

    set -a; . .stack/stack.env; set +a      # PREFECT_API_URL, MLFLOW_TRACKING_URI, credentials

PostgreSQL comes from the machine (Debian's ``postgresql`` package: ``/usr/lib/postgresql``);
the servers are the project's own Python packages, so clients and servers have one version.
"""

from __future__ import annotations

import os
import secrets
import shutil
import signal
import subprocess
import sys
import time
import urllib.error
import urllib.request
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

HOST = "127.0.0.1"
POSTGRES_PORT = 5433
PREFECT_PORT = 4200
MLFLOW_PORT = 5000
POSTGRES_USER = "gcurriculum"
MLFLOW_ADMIN = "gcurriculum"
WORK_POOL = "gcurriculum-process"
DATABASES = ("prefect", "mlflow", "mlflow_auth")
STARTUP_SECONDS = 120


class StackError(RuntimeError):
    """The stack cannot be brought up or down (one-line message)."""


@dataclass(frozen=True)
class Service:
    """One process of the stack, described once for both ``stack up`` and compose.yaml."""

    name: str
    port: int | None
    health: str
    """What says it is up: a URL path on its port, or ``pg_isready``."""
    depends_on: tuple[str, ...] = ()
    command: tuple[str, ...] = ()
    """Its command line (compose form; ``{placeholders}`` are filled from the env file)."""
    environment: dict[str, str] = field(default_factory=dict)


SERVICES: tuple[Service, ...] = (
    Service("postgres", POSTGRES_PORT, "pg_isready"),
    Service(
        "prefect",
        PREFECT_PORT,
        "/api/health",
        depends_on=("postgres",),
        command=("prefect", "server", "start", "--host", "{host}", "--port", "{prefect_port}"),
        environment={
            "PREFECT_API_DATABASE_CONNECTION_URL": (
                "postgresql+asyncpg://{POSTGRES_USER}:{POSTGRES_PASSWORD}@{postgres}:"
                "{postgres_port}/prefect"
            ),
            "PREFECT_SERVER_ANALYTICS_ENABLED": "false",
        },
    ),
    Service(
        "mlflow",
        MLFLOW_PORT,
        "/health",
        depends_on=("postgres",),
        command=(
            "mlflow",
            "server",
            "--app-name",
            "basic-auth",
            "--backend-store-uri",
            "postgresql+psycopg://{POSTGRES_USER}:{POSTGRES_PASSWORD}@{postgres}:{postgres_port}/mlflow",
            "--artifacts-destination",
            "{artifacts}",
            "--host",
            "{host}",
            "--port",
            "{mlflow_port}",
            "--workers",
            "1",
        ),
        environment={
            "MLFLOW_AUTH_CONFIG_PATH": "{auth_config}",
            "MLFLOW_FLASK_SERVER_SECRET_KEY": "{MLFLOW_FLASK_SERVER_SECRET_KEY}",
        },
    ),
    Service(
        "worker",
        None,
        "prefect work-pool inspect",
        depends_on=("prefect", "mlflow"),
        command=("prefect", "worker", "start", "--pool", WORK_POOL),
        environment={
            "PREFECT_API_URL": "http://{prefect}:{prefect_port}/api",
            "MLFLOW_TRACKING_URI": "http://{mlflow}:{mlflow_port}",
            "MLFLOW_TRACKING_USERNAME": "{MLFLOW_TRACKING_USERNAME}",
            "MLFLOW_TRACKING_PASSWORD": "{MLFLOW_TRACKING_PASSWORD}",
        },
    ),
)


def auth_config(database_uri: str) -> str:
    """MLflow's basic-auth config: every request needs a user; new users may only read. The
    admin's password comes from ``MLFLOW_AUTH_ADMIN_PASSWORD`` (never written here)."""
    return (
        "[mlflow]\n"
        "default_permission = READ\n"
        f"database_uri = {database_uri}\n"
        f"admin_username = {MLFLOW_ADMIN}\n"
        "authorization_function = mlflow.server.auth:authenticate_request_basic_auth\n"
    )


def auth_database_uri(values: dict[str, str], host: str, port: int) -> str:
    return (
        f"postgresql+psycopg://{values['POSTGRES_USER']}:{values['POSTGRES_PASSWORD']}@{host}:{port}"
        "/mlflow_auth"
    )


def initdb_sql() -> str:
    """The databases of the stack (docker/initdb.sql; ``stack up`` creates the same)."""
    return "".join(f"CREATE DATABASE {name};\n" for name in DATABASES)


# -- the local stack -------------------------------------------------------------------------


PORT_KEYS = {"postgres": "STACK_POSTGRES_PORT", "prefect": "STACK_PREFECT_PORT",
             "mlflow": "STACK_MLFLOW_PORT"}  # fmt: skip


class Stack:
    """The stack in ``root`` (default ``.stack/`` of the working directory). ``ports``
    (postgres, prefect, mlflow) apply when the stack is first made; they are kept in its env
    file from then on."""

    def __init__(self, root: Path, ports: dict[str, int] | None = None) -> None:
        root = Path(root).absolute()  # the servers run in other directories (PostgreSQL: its own)
        self.root = root
        self._requested = {s.name: s.port for s in SERVICES if s.port is not None}
        self._requested.update(ports or {})
        self.env_file = root / "stack.env"
        self.logs = root / "logs"
        self.pids = root / "pids"
        self.pgdata = root / "postgres"
        self.artifacts = root / "mlartifacts"

    # credentials and environment ------------------------------------------------------------
    def credentials(self) -> dict[str, str]:
        """The env file's values, generated at first use (mode 0600, never committed); a
        value a newer version needs is added to an existing file, the others kept."""
        existing: dict[str, str] = {}
        if self.env_file.exists():
            pairs = (line.split("=", 1) for line in self.env_file.read_text().splitlines())
            existing = {p[0]: p[1] for p in pairs if len(p) == 2 and not p[0].startswith("#")}
        ports = {
            name: int(existing.get(key, self._requested[name])) for name, key in PORT_KEYS.items()
        }
        values = {
            **{key: str(ports[name]) for name, key in PORT_KEYS.items()},
            "POSTGRES_USER": POSTGRES_USER,
            "POSTGRES_PASSWORD": secrets.token_urlsafe(24),
            "MLFLOW_TRACKING_USERNAME": MLFLOW_ADMIN,
            "MLFLOW_TRACKING_PASSWORD": secrets.token_urlsafe(24),
            "MLFLOW_FLASK_SERVER_SECRET_KEY": secrets.token_urlsafe(32),
            "PREFECT_API_URL": f"http://{HOST}:{ports['prefect']}/api",
            "MLFLOW_TRACKING_URI": f"http://{HOST}:{ports['mlflow']}",
            **existing,
        }
        if values != existing:
            self.root.mkdir(parents=True, exist_ok=True)
            (self.root / ".gitignore").write_text("*\n")
            text = "# generated by `gcurriculum stack up`; keep it private\n"
            self.env_file.write_text(text + "".join(f"{k}={v}\n" for k, v in values.items()))
            self.env_file.chmod(0o600)
        return values

    def _fill(self, template: str, values: dict[str, str]) -> str:
        return template.format(
            host=HOST,
            postgres=HOST,
            prefect=HOST,
            mlflow=HOST,
            postgres_port=self.port("postgres"),
            prefect_port=self.port("prefect"),
            mlflow_port=self.port("mlflow"),
            artifacts=self.artifacts,
            auth_config=self.root / "basic_auth.ini",
            **values,
        )

    def port(self, name: str) -> int:
        return int(self.credentials()[PORT_KEYS[name]])

    # processes --------------------------------------------------------------------------------
    def _pid(self, name: str) -> int | None:
        path = self.pids / f"{name}.pid"
        if not path.exists():
            return None
        pid = int(path.read_text().split()[0])
        try:
            os.kill(pid, 0)
        except OSError:
            return None
        return pid

    def _spawn(self, service: Service, values: dict[str, str]) -> None:
        if self._pid(service.name) is not None:
            return
        self.logs.mkdir(parents=True, exist_ok=True)
        self.pids.mkdir(parents=True, exist_ok=True)
        env = {**os.environ, **{k: self._fill(v, values) for k, v in service.environment.items()}}
        if service.name == "prefect":  # the server itself: no client pointing elsewhere
            env.pop("PREFECT_API_URL", None)
        env["PREFECT_HOME"] = str(self.root / "prefect-home")
        command = [self._fill(part, values) for part in service.command]
        command[0] = str(Path(sys.executable).with_name(command[0]))
        log = (self.logs / f"{service.name}.log").open("ab")
        process = subprocess.Popen(
            command, stdout=log, stderr=subprocess.STDOUT, env=env, start_new_session=True
        )
        (self.pids / f"{service.name}.pid").write_text(str(process.pid))

    def _healthy(self, service: Service) -> bool:
        if service.name == "postgres":
            ready = self._pg("pg_isready", "-h", HOST, "-p", str(self.port("postgres")))
            return ready.returncode == 0
        if service.port is None:
            return self._pid(service.name) is not None
        try:
            url = f"http://{HOST}:{self.port(service.name)}{service.health}"
            with urllib.request.urlopen(url, timeout=2) as response:
                return response.status == 200
        except (urllib.error.URLError, OSError):
            return False

    def _wait(self, service: Service) -> None:
        deadline = time.monotonic() + STARTUP_SECONDS
        while time.monotonic() < deadline:
            if self._healthy(service):
                return
            if service.name != "postgres" and self._pid(service.name) is None:
                break
            time.sleep(1)
        log = self.logs / f"{service.name}.log"
        raise StackError(f"{service.name}: did not come up within {STARTUP_SECONDS} s; see {log}")

    # PostgreSQL ------------------------------------------------------------------------------
    @staticmethod
    def _pg_bin() -> Path:
        found = sorted(Path("/usr/lib/postgresql").glob("*/bin/pg_ctl"))
        if found:
            return found[-1].parent
        on_path = shutil.which("pg_ctl")
        if on_path:
            return Path(on_path).parent
        raise StackError(
            "postgres: no PostgreSQL server found (on Debian/Ubuntu: apt-get install postgresql)"
        )

    def _as_owner(self) -> list[str]:
        """PostgreSQL refuses to run as root: as root, run it as the system user postgres."""
        return ["runuser", "-u", "postgres", "--"] if os.geteuid() == 0 else []

    def _pg(self, tool: str, *args: str, **kwargs: object) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [*self._as_owner(), str(self._pg_bin() / tool), *args],
            capture_output=True,
            text=True,
            **kwargs,  # type: ignore[arg-type]
        )

    def _postgres_up(self, values: dict[str, str]) -> None:
        if os.geteuid() == 0:
            reach = subprocess.run(
                ["runuser", "-u", "postgres", "--", "test", "-x", str(self.root)]
            )
            if reach.returncode != 0:
                raise StackError(
                    f"postgres: as root the stack runs PostgreSQL as the user postgres, who "
                    f"cannot reach {self.root.resolve()} (give its parent folders o+x, or use "
                    "--dir elsewhere)"
                )
        if not (self.pgdata / "PG_VERSION").exists():
            self.pgdata.mkdir(parents=True, exist_ok=True)
            password_file = self.root / ".pgpass-init"
            password_file.write_text(values["POSTGRES_PASSWORD"] + "\n")
            if os.geteuid() == 0:
                shutil.chown(self.root, "postgres")
                shutil.chown(self.pgdata, "postgres")
                shutil.chown(password_file, "postgres")
            init = self._pg(
                "initdb", "-D", str(self.pgdata), "-U", values["POSTGRES_USER"],
                "--auth=scram-sha-256", f"--pwfile={password_file}",
            )  # fmt: skip
            password_file.unlink()
            if init.returncode != 0:
                raise StackError(f"postgres: initdb failed: {init.stderr.strip()}")
        if not self._healthy(SERVICES[0]):
            start = self._pg(
                "pg_ctl", "-D", str(self.pgdata), "-l", str(self.pgdata / "server.log"),
                "-o", f"-h {HOST} -p {self.port('postgres')} -k {self.pgdata}", "-w", "start",
            )  # fmt: skip
            if start.returncode != 0:
                raise StackError(f"postgres: pg_ctl start failed: {start.stderr.strip()}")
        env = {**os.environ, "PGPASSWORD": values["POSTGRES_PASSWORD"]}
        for database in DATABASES:
            self._pg(
                "createdb",
                "-h",
                HOST,
                "-p",
                str(self.port("postgres")),
                "-U",
                values["POSTGRES_USER"],
                database,
                env=env,
            )  # an existing database is fine

    # commands ----------------------------------------------------------------------------------
    def up(self, report: Callable[[str], None] = print) -> dict[str, str]:
        """Start whatever is not running yet, in dependency order; the env file's values."""
        values = self.credentials()
        self.logs.mkdir(parents=True, exist_ok=True)
        self.artifacts.mkdir(parents=True, exist_ok=True)
        self._postgres_up(values)
        report(f"postgres  {HOST}:{self.port('postgres')}")
        database = auth_database_uri(values, HOST, self.port("postgres"))
        (self.root / "basic_auth.ini").write_text(auth_config(database))
        (self.root / "basic_auth.ini").chmod(0o600)
        for service in SERVICES[1:3]:
            extra = {}
            if service.name == "mlflow":
                extra = {"MLFLOW_AUTH_ADMIN_PASSWORD": values["MLFLOW_TRACKING_PASSWORD"]}
            self._spawn(
                Service(
                    service.name,
                    service.port,
                    service.health,
                    service.depends_on,
                    service.command,
                    {**service.environment, **extra},
                ),
                values,
            )
        for service in SERVICES[1:3]:
            self._wait(service)
            report(f"{service.name:9s} http://{HOST}:{self.port(service.name)}")
        client_env = {**os.environ, **values, "PREFECT_HOME": str(self.root / "prefect-home")}
        pool = subprocess.run(
            [str(Path(sys.executable).with_name("prefect")), "work-pool", "create", WORK_POOL,
             "--type", "process", "--overwrite"],
            env=client_env, capture_output=True, text=True,
        )  # fmt: skip
        if pool.returncode != 0:
            raise StackError(f"worker: cannot create work pool {WORK_POOL}: {pool.stderr.strip()}")
        self._spawn(SERVICES[3], values)
        self._wait(SERVICES[3])
        report(f"worker    pool {WORK_POOL}")
        return values

    def down(self, report: Callable[[str], None] = print) -> None:
        """Stop the worker and the servers, then PostgreSQL."""
        for service in reversed(SERVICES[1:]):
            pid = self._pid(service.name)
            if pid is None:
                continue
            os.killpg(pid, signal.SIGTERM)
            deadline = time.monotonic() + 30
            while self._pid(service.name) is not None and time.monotonic() < deadline:
                time.sleep(0.5)
            if self._pid(service.name) is not None:
                os.killpg(pid, signal.SIGKILL)
            (self.pids / f"{service.name}.pid").unlink(missing_ok=True)
            report(f"stopped {service.name}")
        if (self.pgdata / "PG_VERSION").exists() and self._healthy(SERVICES[0]):
            self._pg("pg_ctl", "-D", str(self.pgdata), "-m", "fast", "-w", "stop")
            report("stopped postgres")

    def status(self) -> dict[str, bool]:
        return {service.name: self._healthy(service) for service in SERVICES}


# -- docker/compose.yaml ----------------------------------------------------------------------


def compose_document() -> dict[str, object]:
    """docker/compose.yaml, generated from `SERVICES` (``tests`` check the file is current).

    One image (docker/Dockerfile) runs both servers and the worker, so clients and servers
    have one version; PostgreSQL is the official image of the same major version as Debian's
    package. Ports are published on 127.0.0.1 only, credentials come from ``stack.env``.
    """
    compose_hosts = {"host": "0.0.0.0", "postgres": "postgres", "prefect": "prefect",
                     "mlflow": "mlflow", "postgres_port": 5432, "prefect_port": PREFECT_PORT,
                     "mlflow_port": MLFLOW_PORT,
                     "artifacts": "/home/gcurriculum/mlartifacts",
                     "auth_config": "/home/gcurriculum/basic_auth.ini"}  # fmt: skip
    env_vars = {
        k: f"${{{k}}}"
        for k in (
            "POSTGRES_USER",
            "POSTGRES_PASSWORD",
            "MLFLOW_TRACKING_USERNAME",
            "MLFLOW_TRACKING_PASSWORD",
            "MLFLOW_FLASK_SERVER_SECRET_KEY",
        )
    }

    def fill(text: str) -> str:
        return text.format(**compose_hosts, **env_vars)

    services: dict[str, object] = {
        "postgres": {
            "image": "postgres:15",
            "environment": {"POSTGRES_DB": "postgres"},
            "volumes": [
                "postgres:/var/lib/postgresql/data",
                "./initdb.sql:/docker-entrypoint-initdb.d/initdb.sql:ro",
            ],
            "env_file": ["../.stack/stack.env"],
            "ports": [f"{HOST}:{POSTGRES_PORT}:5432"],
            "healthcheck": {
                "test": ["CMD-SHELL", "pg_isready -U $${POSTGRES_USER} -d mlflow_auth"],
                "interval": "5s",
                "retries": 20,
            },
            "restart": "unless-stopped",
        }
    }
    for service in SERVICES[1:]:
        command = [fill(part) for part in service.command]
        environment = {k: fill(v) for k, v in service.environment.items()}
        if service.name == "mlflow":
            environment["MLFLOW_AUTH_ADMIN_PASSWORD"] = "${MLFLOW_TRACKING_PASSWORD}"
            # MLflow reads the auth database from a file only: written from the env, then exec
            write = "gcurriculum stack auth-config --host postgres --port 5432 --out {auth}"
            command = [
                "sh", "-c",
                write.format(auth=compose_hosts["auth_config"]) + " && exec " + " ".join(command),
            ]  # fmt: skip
        entry: dict[str, object] = {
            "build": {"context": "..", "dockerfile": "docker/Dockerfile"},
            "image": "genetic-curriculum:local",
            "entrypoint": [],
            "command": command,
            "environment": environment,
            "env_file": ["../.stack/stack.env"],
            "depends_on": {d: {"condition": "service_healthy"} for d in service.depends_on},
            "restart": "unless-stopped",
        }
        if service.port is not None:
            entry["ports"] = [f"{HOST}:{service.port}:{service.port}"]
            entry["healthcheck"] = {
                "test": [
                    "CMD", "python", "-c",
                    "import urllib.request,sys; sys.exit(urllib.request.urlopen("
                    f"'http://127.0.0.1:{service.port}{service.health}').status != 200)",
                ],
                "interval": "10s",
                "retries": 30,
            }  # fmt: skip
        else:
            entry["healthcheck"] = {
                "test": ["CMD-SHELL", f"prefect work-pool inspect {WORK_POOL} > /dev/null"],
                "interval": "30s",
                "retries": 10,
            }
            entry["command"] = [
                "sh", "-c",
                f"prefect work-pool create {WORK_POOL} --type process --overwrite && exec "
                + " ".join(command),
            ]  # fmt: skip
            entry["volumes"] = ["runs:/home/gcurriculum/runs"]
        if service.name == "mlflow":
            entry["volumes"] = ["mlartifacts:/home/gcurriculum/mlartifacts"]
        services[service.name] = entry
    return {
        "name": "genetic-curriculum",
        "services": services,
        "volumes": {"postgres": {}, "mlartifacts": {}, "runs": {}},
    }


COMPOSE_HEADER = """\
# GENERATED by `gcurriculum stack compose` from flows/stack.py (SERVICES): edit that, not this.
# The stack of `gcurriculum stack up`, in containers: PostgreSQL, the Prefect server and the
# MLflow tracking server (basic auth) on it, and a process worker. Ports on 127.0.0.1 only;
# credentials from ../.stack/stack.env (made by `gcurriculum stack up`, or by hand).
#   docker compose -f docker/compose.yaml up --build -d
"""
