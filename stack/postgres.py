"""The stack's PostgreSQL cluster: made once with a superuser that only ``stack up`` uses,
then one role per service owning its one database, which no other role may connect to.

PostgreSQL comes from the machine (Debian's ``postgresql`` package: ``/usr/lib/postgresql``).
As root it runs as the system user ``postgres``. No password is ever on a command line: initdb
reads it from a 0600 file, the tools get it in ``PGPASSWORD``, SQL through psql's stdin.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

from stack.credentials import write_private
from stack.services import DATABASES, HOST


class PostgresError(RuntimeError):
    """PostgreSQL cannot be set up or started (one-line message)."""


def pg_bin() -> Path:
    found = sorted(Path("/usr/lib/postgresql").glob("*/bin/pg_ctl"))
    if found:
        return found[-1].parent
    on_path = shutil.which("pg_ctl")
    if on_path:
        return Path(on_path).parent
    raise PostgresError(
        "postgres: no PostgreSQL server found (on Debian/Ubuntu: apt-get install postgresql)"
    )


def _as_owner() -> list[str]:
    """PostgreSQL refuses to run as root: as root, run it as the system user postgres."""
    return ["runuser", "-u", "postgres", "--"] if os.geteuid() == 0 else []


def run(tool: str, *args: str, env: dict[str, str] | None = None, stdin: str | None = None
        ) -> subprocess.CompletedProcess[str]:  # fmt: skip
    return subprocess.run(
        [*_as_owner(), str(pg_bin() / tool), *args],
        capture_output=True,
        text=True,
        env=env,
        input=stdin,
    )


def ready(port: int) -> bool:
    return run("pg_isready", "-h", HOST, "-p", str(port)).returncode == 0


def _literal(text: str) -> str:
    return "'" + text.replace("'", "''") + "'"


def roles_sql() -> list[tuple[str, str]]:
    """(database to run in, SQL template) making every service role and its database;
    ``{password_key}`` placeholders are filled with the roles' passwords."""
    steps = []
    for db in DATABASES.values():
        steps.append(
            (
                "postgres",
                f"DO $$ BEGIN IF NOT EXISTS (SELECT FROM pg_roles WHERE rolname = '{db.role}') "
                f"THEN CREATE ROLE {db.role} LOGIN; END IF; END $$;\n"
                f"ALTER ROLE {db.role} WITH LOGIN NOSUPERUSER NOCREATEDB NOCREATEROLE "
                f"PASSWORD {{{db.password_key}}};\n",
            )
        )
    return steps


class Cluster:
    """The cluster in ``data`` (listening on ``HOST:port``)."""

    def __init__(self, data: Path, port: int) -> None:
        self.data = data
        self.port = port

    def init(self, superuser: str, password: str) -> None:
        if (self.data / "PG_VERSION").exists():
            return
        self.data.mkdir(mode=0o700, parents=True, exist_ok=True)
        password_file = self.data.parent / ".pgpass-init"
        write_private(password_file, password + "\n")
        try:
            if os.geteuid() == 0:
                shutil.chown(self.data, "postgres")
                shutil.chown(password_file, "postgres")
            made = run(
                "initdb", "-D", str(self.data), "-U", superuser, "--auth=scram-sha-256",
                f"--pwfile={password_file}",
            )  # fmt: skip
        finally:
            password_file.unlink(missing_ok=True)
        if made.returncode != 0:
            raise PostgresError(f"postgres: initdb failed: {made.stderr.strip()}")

    def start(self) -> None:
        if ready(self.port):
            return
        started = run(
            "pg_ctl", "-D", str(self.data), "-l", str(self.data / "server.log"),
            "-o", f"-h {HOST} -p {self.port} -k {self.data}", "-w", "start",
        )  # fmt: skip
        if started.returncode != 0:
            raise PostgresError(f"postgres: pg_ctl start failed: {started.stderr.strip()}")

    def stop(self) -> bool:
        if not (self.data / "PG_VERSION").exists() or not ready(self.port):
            return False
        run("pg_ctl", "-D", str(self.data), "-m", "fast", "-w", "stop")
        return True

    def _psql(self, user: str, password: str, database: str, sql: str) -> None:
        env = {"PATH": os.environ.get("PATH", ""), "PGPASSWORD": password}
        done = run(
            "psql", "-h", HOST, "-p", str(self.port), "-U", user, "-d", database,
            "-v", "ON_ERROR_STOP=1", "-q", env=env, stdin=sql,
        )  # fmt: skip
        if done.returncode != 0:
            raise PostgresError(f"postgres: setting up {database} failed: {done.stderr.strip()}")

    def provision(self, superuser: str, password: str, values: dict[str, str]) -> None:
        """One role per service, owning its database; only it (and the superuser) may connect."""
        quoted = {db.password_key: _literal(values[db.password_key]) for db in DATABASES.values()}
        for database, template in roles_sql():
            self._psql(superuser, password, database, template.format(**quoted))
        env = {"PATH": os.environ.get("PATH", ""), "PGPASSWORD": password}
        for db in DATABASES.values():
            run(
                "createdb",
                "-h",
                HOST,
                "-p",
                str(self.port),
                "-U",
                superuser,
                "-O",
                db.role,
                db.name,
                env=env,
            )  # fmt: skip  (an existing database is fine)
            self._psql(
                superuser,
                password,
                "postgres",
                f"ALTER DATABASE {db.name} OWNER TO {db.role};\n"
                f"REVOKE ALL ON DATABASE {db.name} FROM PUBLIC;\n"
                f"GRANT CONNECT, TEMPORARY ON DATABASE {db.name} TO {db.role};\n",
            )
            self._psql(superuser, password, db.name, f"ALTER SCHEMA public OWNER TO {db.role};\n")
