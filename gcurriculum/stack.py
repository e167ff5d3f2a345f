"""``gcurriculum stack up | down | status | init | compose | auth-config | runner-user | exec``:
the server stack."""

from __future__ import annotations

# The commands import what they run inside their bodies (see gcurriculum/__init__.py): --help
# and a refused input answer before torch, JAX, Prefect's engine or MLflow load.
import os
from pathlib import Path
from typing import Annotated

import typer

from flows.console import out
from gcurriculum.support import fail

StackDir = Annotated[Path, typer.Option("--dir", help="Where the stack keeps its state.")]


app = typer.Typer()
stack_app = typer.Typer(
    help="PostgreSQL + Prefect server + MLflow server (auth) + worker, on 127.0.0.1.",
    no_args_is_help=True,
)
app.add_typer(stack_app, name="stack")


@stack_app.command()
def up(directory: StackDir = Path(".stack")) -> None:
    """Start the stack (credentials are generated into DIR/stack.env on first use)."""
    from stack import Stack, StackError

    try:
        Stack(directory).up(lambda line: out.print(line, highlight=False))
    except StackError as error:
        raise fail(str(error)) from None
    out.print(f"point runs at it: set -a; . {directory / 'client.env'}; set +a", highlight=False)


@stack_app.command()
def down(directory: StackDir = Path(".stack")) -> None:
    """Stop everything `stack up` started (data stays in DIR)."""
    from stack import Stack

    Stack(directory).down(lambda line: out.print(line, highlight=False))


@stack_app.command()
def status(directory: StackDir = Path(".stack")) -> None:
    """Which services are up (exit 1 if any is down)."""
    from stack import Stack

    states = Stack(directory).status()
    for name, healthy in states.items():
        out.print(f"{name:9s} {'up' if healthy else 'down'}", highlight=False)
    if not all(states.values()):
        raise typer.Exit(code=1)


@stack_app.command()
def init(directory: StackDir = Path(".stack")) -> None:
    """Generate the credentials (DIR/stack.env, the clients' DIR/client.env) and the compose env
    files (DIR/compose/), and start nothing: what `docker compose -f docker/compose.yaml up`
    needs."""
    from stack import Stack, StackError
    from stack.compose import write_compose_files

    try:
        stack = Stack(directory)
        values = stack.credentials()
    except StackError as error:
        raise fail(str(error)) from None
    stack.write_client_file(values)
    written = write_compose_files(values, directory / "compose")
    out.print(
        f"wrote {directory / 'stack.env'}, {directory / 'client.env'} and {len(written)} files "
        f"in {directory / 'compose'}"
    )


@stack_app.command()
def compose(
    out_dir: Annotated[Path, typer.Option("--out", help="Folder to write into.")] = Path("docker"),
) -> None:
    """(Re)generate docker/compose.yaml and docker/initdb.sh from the stack's description."""
    import yaml

    from stack.compose import COMPOSE_HEADER, compose_document, initdb_script

    text = COMPOSE_HEADER + yaml.safe_dump(compose_document(), sort_keys=False, width=100)
    (out_dir / "compose.yaml").write_text(text)
    (out_dir / "initdb.sh").write_text(initdb_script())
    (out_dir / "initdb.sh").chmod(0o755)
    out.print(f"wrote {out_dir / 'compose.yaml'} and {out_dir / 'initdb.sh'}")


@stack_app.command("auth-config")
def auth_config_command(out_file: Annotated[Path, typer.Option("--out")]) -> None:
    """Write MLflow's basic-auth config (0600) from the MLflow container's own environment."""
    from stack.compose import auth_config_from_environment
    from stack.credentials import write_private

    try:
        write_private(out_file, auth_config_from_environment(dict(os.environ)))
    except KeyError as error:
        raise fail(f"environment: {error.args[0]} is not set") from None


@stack_app.command("runner-user")
def runner_user_command(
    url: Annotated[str, typer.Option(help="The MLflow server.")] = "http://127.0.0.1:5000",
    wait: Annotated[float, typer.Option(help="Seconds to wait for it to answer.")] = 180.0,
) -> None:
    """Make MLflow's runner user (or set its password) as the admin, from this process's
    environment (MLFLOW_ADMIN_* and MLFLOW_RUNNER_*): what `stack up` does, for the MLflow
    container of docker/compose.yaml."""
    from stack.compose import RUNNER_MAKER_KEYS
    from stack.users import UserApi, UserApiError, ensure_runner, wait_until_up

    missing = [key for key in RUNNER_MAKER_KEYS if not os.environ.get(key)]
    if missing:
        raise fail(f"environment: {missing[0]} is not set")
    try:
        wait_until_up(url, wait)
        api = UserApi(url, os.environ["MLFLOW_ADMIN_USERNAME"], os.environ["MLFLOW_ADMIN_PASSWORD"])
        made = ensure_runner(
            api, os.environ["MLFLOW_RUNNER_USERNAME"], os.environ["MLFLOW_RUNNER_PASSWORD"]
        )
    except UserApiError as error:
        raise fail(str(error)) from None
    out.print(f"runner user {os.environ['MLFLOW_RUNNER_USERNAME']} {'made' if made else 'kept'}")


@stack_app.command(
    "exec", context_settings={"allow_interspersed_args": False, "ignore_unknown_options": True}
)
def exec_command(
    command: Annotated[list[str], typer.Argument(help="The program and its arguments.")],
    user: Annotated[
        str | None, typer.Option(help="Run it as this user when started as root.")
    ] = None,
    secrets_dir: Annotated[
        str, typer.Option(help="Where the secret files are mounted.")
    ] = "/run/secrets",
) -> None:
    """Run a command with every X_FILE variable naming a file in the secrets folder turned into
    X, the file's content (how the containers of docker/compose.yaml get their secrets), as
    USER when started as root."""
    from stack.secret_files import SecretFileError, run_with_secrets

    try:
        run_with_secrets(command, user, secrets_dir)
    except SecretFileError as error:
        raise fail(str(error)) from None
    except OSError as error:
        raise fail(f"command: cannot run {command[0]} ({error.strerror})") from None
