"""The services of the stack, described once, by name, for both ``gcurriculum stack up`` and
docker/compose.yaml: what each runs, where it listens, what says it is up, what it depends on,
and which secrets it gets (each service only its own)."""

from __future__ import annotations

from dataclasses import dataclass, field

HOST = "127.0.0.1"
WORK_POOL = "gcurriculum-process"


@dataclass(frozen=True)
class Database:
    """One PostgreSQL database, owned by a role of its own (the service that uses it)."""

    name: str
    role: str
    password_key: str
    """The env-file key of the role's password."""


DATABASES: dict[str, Database] = {
    db.name: db
    for db in (
        Database("prefect", "prefect", "PREFECT_DB_PASSWORD"),
        Database("mlflow", "mlflow", "MLFLOW_DB_PASSWORD"),
        Database("mlflow_auth", "mlflow_auth", "MLFLOW_AUTH_DB_PASSWORD"),
    )
}
"""Every database of the stack, each owned by its own role, which may connect to it only."""


@dataclass(frozen=True)
class Service:
    """One process of the stack."""

    name: str
    port_key: str | None
    """The env-file key of its port (None: it listens nowhere)."""
    default_port: int | None
    health: str
    """What says it is up: a URL path on its port, ``pg_isready``, or a running process."""
    depends_on: tuple[str, ...] = ()
    command: tuple[str, ...] = ()
    """Its command line; ``{placeholders}`` are the stack's hosts, ports and paths. No secret
    is ever part of it: secrets reach a service through its environment (`environment`) or a
    0600 file."""
    environment: dict[str, str] = field(default_factory=dict)
    """Its environment: ``{placeholders}`` filled from the env file and the stack's layout.
    A service gets these and nothing else of the env file."""


POSTGRES = Service("postgres", "STACK_POSTGRES_PORT", 5433, "pg_isready")
PREFECT = Service(
    "prefect",
    "STACK_PREFECT_PORT",
    4200,
    "/api/health",
    depends_on=("postgres",),
    command=("prefect", "server", "start", "--host", "{bind}", "--port", "{prefect_port}"),
    environment={
        "PREFECT_API_DATABASE_CONNECTION_URL": (
            "postgresql+asyncpg://prefect:{PREFECT_DB_PASSWORD}@{postgres}:{postgres_port}/prefect"
        ),
        "PREFECT_SERVER_API_AUTH_STRING": "{PREFECT_API_AUTH_STRING}",
        "PREFECT_SERVER_ANALYTICS_ENABLED": "false",
        "PREFECT_HOME": "{home}/prefect",
    },
)
MLFLOW = Service(
    "mlflow",
    "STACK_MLFLOW_PORT",
    5000,
    "/health",
    depends_on=("postgres",),
    command=(
        "mlflow",
        "server",
        "--app-name",
        "basic-auth",
        "--artifacts-destination",
        "{artifacts}",
        "--host",
        "{bind}",
        "--port",
        "{mlflow_port}",
        "--workers",
        "1",
    ),
    environment={
        "MLFLOW_BACKEND_STORE_URI": (
            "postgresql+psycopg://mlflow:{MLFLOW_DB_PASSWORD}@{postgres}:{postgres_port}/mlflow"
        ),
        "MLFLOW_AUTH_CONFIG_PATH": "{auth_config}",
        "MLFLOW_FLASK_SERVER_SECRET_KEY": "{MLFLOW_FLASK_SERVER_SECRET_KEY}",
        # MLflow's job runner (huey consumers) costs CPU at idle and no feature here uses it
        "MLFLOW_SERVER_ENABLE_JOB_EXECUTION": "false",
    },
)
WORKER = Service(
    "worker",
    None,
    None,
    "process",
    depends_on=("prefect", "mlflow"),
    command=("prefect", "worker", "start", "--pool", WORK_POOL),
    environment={
        "PREFECT_API_URL": "http://{prefect}:{prefect_port}/api",
        "PREFECT_API_AUTH_STRING": "{PREFECT_API_AUTH_STRING}",
        "MLFLOW_TRACKING_URI": "http://{mlflow}:{mlflow_port}",
        # the runner, never the admin: its flow runs write runs and versions, nothing more
        "MLFLOW_TRACKING_USERNAME": "{MLFLOW_RUNNER_USERNAME}",
        "MLFLOW_TRACKING_PASSWORD": "{MLFLOW_RUNNER_PASSWORD}",
        "PREFECT_HOME": "{home}/worker",
    },
)
SERVICES: dict[str, Service] = {s.name: s for s in (POSTGRES, PREFECT, MLFLOW, WORKER)}
"""Every service, in start order (each after what it depends on)."""
SERVERS = (PREFECT, MLFLOW)
"""The two servers, started together once PostgreSQL is up."""


AUTH_CACHE_SECONDS = 60
"""How long MLflow's server keeps a verified password (MLflow's own cache, off by default):
without it every request hashes the password again (`perf/stack_load.py`, docs/scaling.md). A
password change or a user's deletion clears it at once."""


def auth_config(
    database_uri: str, admin: str, password: str, cache_seconds: int = AUTH_CACHE_SECONDS
) -> str:
    """MLflow's basic-auth config: every request needs a user; new users may only read; a
    verified password is kept ``cache_seconds`` (0: never; `perf/stack_load.py` compares).
    The admin's name and password are in it (the form every MLflow 3 reads), so it is written
    0600 and its path, not its content, is what the server is given."""
    return (
        "[mlflow]\n"
        "default_permission = READ\n"
        f"auth_cache_ttl_seconds = {cache_seconds}\n"
        f"database_uri = {database_uri}\n"
        f"admin_username = {admin}\n"
        f"admin_password = {password}\n"
        "authorization_function = mlflow.server.auth:authenticate_request_basic_auth\n"
    )
