"""docker/compose.yaml and the files it reads, generated from the stack's description
(`stack.services`).

Each service gets its secrets as compose ``secrets:`` (files under ``/run/secrets/``, never in
its environment, which ``docker inspect`` shows) and its other settings from an env file of its
own (``.stack/compose/<service>.env``), naming each secret ``X`` by ``X_FILE``; both are made by
``gcurriculum stack init`` from the stack's credentials (``.stack/compose/secrets/``, 0600).
PostgreSQL's image reads ``POSTGRES_PASSWORD_FILE`` itself, and its entry command exports the
role passwords docker/initdb.sh reads (it makes one role per service); this project's image
starts each command as root through ``gcurriculum stack exec`` (`stack.secret_files`), which
reads the files (a file secret keeps the host file's owner and mode 0600) and gives up root for
the image's user. The MLflow container writes its basic-auth config (database URI and admin
password) into a 0600 file at start (``gcurriculum stack auth-config``), since MLflow reads the
auth database's URI from a file only. The compose file holds no ``${...}`` interpolation of a
secret, so no command line, ``--env-file`` or shell variable can leave a password blank.
"""

from __future__ import annotations

from pathlib import Path

from stack import credentials
from stack.secret_files import SECRETS_DIR, SUFFIX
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


def service_environments(values: dict[str, str]) -> dict[str, dict[str, str]]:
    """What each service's processes need in their environment (its own values only, filled
    for the containers), secrets and settings alike."""
    fill = {**IN_CONTAINER, **values}
    environments = {"postgres": postgres_environment(values)}
    for service in (*SERVERS, WORKER):
        environment = {k: v.format(**fill) for k, v in service.environment.items()}
        if service is MLFLOW:
            db = DATABASES["mlflow_auth"]
            environment |= {
                AUTH_DATABASE_URI: f"postgresql+psycopg://{db.role}:{values[db.password_key]}"
                f"@postgres:5432/{db.name}",
                **{key: values[key] for key in RUNNER_MAKER_KEYS},
            }
        environments[service.name] = environment
    return environments


def secret_name(service: str, key: str) -> str:
    """The compose secret that holds ``key`` of ``service`` (its file's name too)."""
    return f"{service}_{key.lower()}"


def service_secrets(values: dict[str, str]) -> dict[str, dict[str, str]]:
    """Per service, its secrets by compose secret name (`secret_name`): the values of the keys
    `credentials.is_secret` names."""
    return {
        service: {
            secret_name(service, key): value
            for key, value in environment.items()
            if credentials.is_secret(key)
        }
        for service, environment in service_environments(values).items()
    }


def service_env_files(values: dict[str, str]) -> dict[str, str]:
    """Each service's env file: its settings, and ``X_FILE`` naming the mounted file of each
    secret ``X`` (no secret value)."""
    files = {}
    for service, environment in service_environments(values).items():
        lines = {
            (f"{key}{SUFFIX}" if credentials.is_secret(key) else key): (
                f"{SECRETS_DIR}/{secret_name(service, key)}"
                if credentials.is_secret(key)
                else value
            )
            for key, value in environment.items()
        }
        files[service] = credentials.render_env(lines)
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
    """Write every service's env file into ``directory`` and each secret into its file under
    ``directory/secrets`` (all 0600).

    Args:
        values: the stack's credentials and settings (``stack.env``).
        directory: ``.stack/compose``.
    """
    written = []
    for name, text in service_env_files(values).items():
        path = directory / f"{name}.env"
        credentials.write_private(path, text)
        written.append(path)
    for secrets in service_secrets(values).values():
        for name, value in secrets.items():
            path = directory / "secrets" / name
            credentials.write_private(path, value + "\n")
            written.append(path)
    return written


def _secret_names() -> dict[str, list[str]]:
    """Per service, the names of its compose secrets (which keys are secret does not depend on
    the values: freshly generated ones stand in)."""
    ports = {name: s.default_port for name, s in SERVICES.items() if s.default_port is not None}
    secrets = service_secrets(credentials.generate({}, ports))
    return {service: list(names) for service, names in secrets.items()}


def _postgres_entrypoint(names: list[str]) -> list[str]:
    """The image's own entry, after exporting the role passwords docker/initdb.sh reads from
    their files (the image reads ``POSTGRES_PASSWORD_FILE`` itself)."""
    exports = []
    for db in DATABASES.values():
        file_key = f"{db.password_key}{SUFFIX}"
        if secret_name("postgres", db.password_key) not in names:
            raise RuntimeError(
                f"{db.password_key} is no secret of postgres' (credentials.is_secret): its "
                "file would not be mounted"
            )
        exports.append(f'export {db.password_key}="$$(cat "$${file_key}")" && unset {file_key}')
    return ["sh", "-c", " && ".join([*exports, "exec docker-entrypoint.sh postgres"])]


IMAGE_USER = "gcurriculum"
"""The user of docker/Dockerfile, whom ``stack exec`` becomes once the secrets are read."""


def _as_image_user(command: list[str]) -> list[str]:
    """``command`` as this project's image runs it: started as root, its secrets read from
    their files, then as `IMAGE_USER` (its files in the user's home stay the user's)."""
    return ["gcurriculum", "stack", "exec", "--user", IMAGE_USER, "--", *command]


def _healthcheck(service: Service) -> dict[str, object]:
    if service is WORKER:
        inspect = f"prefect work-pool inspect {WORK_POOL} > /dev/null"
        return {
            "test": ["CMD", *_as_image_user(["sh", "-c", inspect])],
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
    names = _secret_names()
    services: dict[str, object] = {
        "postgres": {
            "image": "postgres:15",
            "entrypoint": _postgres_entrypoint(names["postgres"]),
            "env_file": [f"{env_dir}/postgres.env"],
            "secrets": names["postgres"],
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
            "user": "root",  # until `stack exec` has read the secrets: then IMAGE_USER
            "entrypoint": [],
            "command": command,
            "env_file": [f"{env_dir}/{service.name}.env"],
            "secrets": names[service.name],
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
        entry["command"] = _as_image_user(list(entry["command"]))  # type: ignore[call-overload]
        services[service.name] = entry
    return {
        "name": "genetic-curriculum",
        "services": services,
        "secrets": {
            name: {"file": f"{env_dir}/secrets/{name}"}
            for service_names in names.values()
            for name in service_names
        },
        "volumes": {"postgres": {}, "mlartifacts": {}, "runs": {}},
    }


def initdb_script() -> str:
    """docker/initdb.sh: the service roles and their databases, from the role passwords the
    container's entry command exports from their secret files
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
# worker. Ports on 127.0.0.1 only. Each service gets its own secrets as files (compose secrets,
# from ../.stack/compose/secrets/, 0600) and its settings from its own env file, naming each
# secret X by X_FILE; `gcurriculum stack init` makes both:
#   gcurriculum stack init && docker compose -f docker/compose.yaml up --build -d
"""
