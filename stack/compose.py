"""docker/compose.yaml and the files it reads, generated from the stack's description
(`stack.services`).

Each service gets its own env file (``.stack/compose/<service>.env``, 0600, made by
``gcurriculum stack init`` from the stack's credentials): only the values that service needs,
already filled in. The MLflow container writes its basic-auth config (database URI and admin
password, from its env file) into a 0600 file at start (``gcurriculum stack auth-config``),
since MLflow reads the auth database's URI from a file only. The compose file itself holds no
``${...}`` interpolation of a secret, so no command line, ``--env-file`` or shell variable can
leave a password blank, and ``docker compose config`` shows each service its own values only.
PostgreSQL's init script (docker/initdb.sh) makes one role per service from its env file.
"""

from __future__ import annotations

from pathlib import Path

from stack import credentials
from stack.services import (
    DATABASES,
    HOST,
    MLFLOW,
    SERVERS,
    SERVICES,
    WORK_POOL,
    WORKER,
    Service,
    auth_config,
)

COMPOSE_DIR = Path(".stack") / "compose"
"""Where ``stack init`` writes the compose env files, relative to the project root."""
IN_CONTAINER = {
    "bind": "0.0.0.0",
    "postgres": "postgres",
    "prefect": "prefect",
    "mlflow": "mlflow",
    "postgres_port": 5432,
    "prefect_port": 4200,
    "mlflow_port": 5000,
    "artifacts": "/home/gcurriculum/mlartifacts",
    "auth_config": "/home/gcurriculum/basic_auth.ini",
    "home": "/home/gcurriculum",
}
"""The placeholders' values inside the containers (compose's service names as hosts)."""


def postgres_environment(values: dict[str, str]) -> dict[str, str]:
    """What the official PostgreSQL image and docker/initdb.sh read."""
    return {
        "POSTGRES_USER": values["POSTGRES_USER"],
        "POSTGRES_PASSWORD": values["POSTGRES_PASSWORD"],
        "POSTGRES_DB": "postgres",
        **{db.password_key: values[db.password_key] for db in DATABASES.values()},
    }


def service_env_files(values: dict[str, str]) -> dict[str, str]:
    """Each service's env file (its own values only, filled for the containers)."""
    fill = {**IN_CONTAINER, **values}
    files = {"postgres": credentials.render_env(postgres_environment(values))}
    for service in (*SERVERS, WORKER):
        environment = {k: v.format(**fill) for k, v in service.environment.items()}
        if service is MLFLOW:
            db = DATABASES["mlflow_auth"]
            environment |= {
                AUTH_DATABASE_URI: f"postgresql+psycopg://{db.role}:{values[db.password_key]}"
                f"@postgres:5432/{db.name}",
                **{key: values[key] for key in RUNNER_MAKER_KEYS},
            }
        files[service.name] = credentials.render_env(environment)
    return files


AUTH_DATABASE_URI = "GCURRICULUM_MLFLOW_AUTH_DATABASE_URI"
"""The MLflow container's env: the auth database `auth_config_from_environment` writes."""
RUNNER_MAKER_KEYS = (
    "MLFLOW_ADMIN_USERNAME",
    "MLFLOW_ADMIN_PASSWORD",
    "MLFLOW_RUNNER_USERNAME",
    "MLFLOW_RUNNER_PASSWORD",
)
"""The MLflow container's env: the admin, for its auth config and to make the runner user
(``gcurriculum stack runner-user``, in the background once the server answers)."""


def auth_config_from_environment(environ: dict[str, str]) -> str:
    """MLflow's auth config from the MLflow container's own environment."""
    return auth_config(
        environ[AUTH_DATABASE_URI],
        environ["MLFLOW_ADMIN_USERNAME"],
        environ["MLFLOW_ADMIN_PASSWORD"],
    )


def write_compose_files(values: dict[str, str], directory: Path) -> list[Path]:
    """Write every service's env file into ``directory`` (0600)."""
    written = []
    for name, text in service_env_files(values).items():
        path = directory / f"{name}.env"
        credentials.write_private(path, text)
        written.append(path)
    return written


def _healthcheck(service: Service) -> dict[str, object]:
    if service is WORKER:
        return {
            "test": ["CMD-SHELL", f"prefect work-pool inspect {WORK_POOL} > /dev/null"],
            "interval": "30s",
            "retries": 10,
        }
    port = IN_CONTAINER[f"{service.name}_port"]
    return {
        "test": [
            "CMD", "python", "-c",
            "import urllib.request,sys; sys.exit(urllib.request.urlopen("
            f"'http://127.0.0.1:{port}{service.health}').status != 200)",
        ],
        "interval": "10s",
        "retries": 30,
    }  # fmt: skip


def compose_document() -> dict[str, object]:
    """docker/compose.yaml (``tests`` check the committed file is current)."""
    env_dir = f"../{COMPOSE_DIR}"
    services: dict[str, object] = {
        "postgres": {
            "image": "postgres:15",
            "env_file": [f"{env_dir}/postgres.env"],
            "volumes": [
                "postgres:/var/lib/postgresql/data",
                "./initdb.sh:/docker-entrypoint-initdb.d/initdb.sh:ro",
            ],
            "ports": [f"{HOST}:{SERVICES['postgres'].default_port}:5432"],
            "healthcheck": {
                "test": ["CMD-SHELL", "pg_isready -U $${POSTGRES_USER} -d mlflow_auth"],
                "interval": "5s",
                "retries": 20,
            },
            "restart": "unless-stopped",
        }
    }
    for service in (*SERVERS, WORKER):
        command = [str(part).format(**IN_CONTAINER) for part in service.command]
        if service is WORKER:
            command = [
                "sh", "-c",
                f"prefect work-pool create {WORK_POOL} --type process --overwrite && exec "
                + " ".join(command),
            ]  # fmt: skip
        entry: dict[str, object] = {
            "build": {"context": "..", "dockerfile": "docker/Dockerfile"},
            "image": "genetic-curriculum:local",
            "entrypoint": [],
            "command": command,
            "env_file": [f"{env_dir}/{service.name}.env"],
            "depends_on": {d: {"condition": "service_healthy"} for d in service.depends_on},
            "healthcheck": _healthcheck(service),
            "restart": "unless-stopped",
        }
        if service.default_port is not None:
            port = IN_CONTAINER[f"{service.name}_port"]
            entry["ports"] = [f"{HOST}:{service.default_port}:{port}"]
        if service is MLFLOW:
            write = f"gcurriculum stack auth-config --out {IN_CONTAINER['auth_config']}"
            mlflow_url = f"http://127.0.0.1:{IN_CONTAINER['mlflow_port']}"
            runner = f"gcurriculum stack runner-user --url {mlflow_url}"
            entry["command"] = [
                "sh", "-c", f"{write} && {{ {runner} & }} && exec {' '.join(command)}"
            ]  # fmt: skip
            entry["volumes"] = ["mlartifacts:/home/gcurriculum/mlartifacts"]
        if service is WORKER:
            entry["volumes"] = ["runs:/home/gcurriculum/runs"]
        services[service.name] = entry
    return {
        "name": "genetic-curriculum",
        "services": services,
        "volumes": {"postgres": {}, "mlartifacts": {}, "runs": {}},
    }


def initdb_script() -> str:
    """docker/initdb.sh: the service roles and their databases, from postgres.env's values
    (the official image runs it once, as the superuser, on an empty data directory)."""
    lines = [
        "#!/bin/sh",
        "# GENERATED by `gcurriculum stack compose`: one role per service, owning its database.",
        "set -eu",
        'psql -v ON_ERROR_STOP=1 --username "$POSTGRES_USER" --dbname postgres <<SQL',
    ]
    for db in DATABASES.values():
        lines += [
            f"CREATE ROLE {db.role} LOGIN PASSWORD '${db.password_key}';",
            f"CREATE DATABASE {db.name} OWNER {db.role};",
            f"REVOKE ALL ON DATABASE {db.name} FROM PUBLIC;",
            f"GRANT CONNECT, TEMPORARY ON DATABASE {db.name} TO {db.role};",
        ]
    lines.append("SQL")
    return "\n".join(lines) + "\n"


COMPOSE_HEADER = """\
# GENERATED by `gcurriculum stack compose` from stack/services.py: edit that, not this.
# The stack of `gcurriculum stack up`, in containers: PostgreSQL (a role per service), the
# Prefect server (API auth) and the MLflow tracking server (basic auth) on it, and a process
# worker. Ports on 127.0.0.1 only. Each service reads its own env file from ../.stack/compose/
# (0600, only that service's secrets), made by `gcurriculum stack init`:
#   gcurriculum stack init && docker compose -f docker/compose.yaml up --build -d
"""
