"""Secrets as files, for the containers of docker/compose.yaml: the ``*_FILE`` convention.

Compose mounts each secret as a file under ``/run/secrets/`` (`docker inspect` shows the
container's environment, so a secret must not be in it); a service's environment then holds
``X_FILE=/run/secrets/...`` where it needs ``X`` (only variables naming a file in that
directory count: ``SSL_CERT_FILE`` and its kind keep their meaning). The official PostgreSQL
image reads such variables itself for its own settings; this project's image starts every
command through `run_with_secrets` (``gcurriculum stack exec``), which sets ``X`` from the
file, removes ``X_FILE`` and, started as root (compose mounts a file secret with the host
file's owner and mode: 0600, readable by root alone in the container), gives up root for the
image's user before it runs the command.
"""

from __future__ import annotations

import os
import pwd
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import NoReturn

SUFFIX = "_FILE"
SECRETS_DIR = "/run/secrets"
"""Where compose mounts a service's secrets."""


class SecretFileError(ValueError):
    """A ``*_FILE`` variable that cannot be used (one line, naming it)."""


def resolved(environ: Mapping[str, str], directory: str = SECRETS_DIR) -> dict[str, str]:
    """``environ`` with each ``X_FILE`` that names a file in ``directory`` replaced by ``X``:
    the file's content, less one trailing newline. `SecretFileError` if ``X`` is set as well
    or the file cannot be read.

    Args:
        environ: an environment (``os.environ``).
        directory: where the secrets are mounted.
    """
    values = dict(environ)
    for key, path in environ.items():
        if not key.endswith(SUFFIX) or Path(path).parent != Path(directory):
            continue
        name = key[: -len(SUFFIX)]
        if name in environ:
            raise SecretFileError(f"{key}: {name} is set too; give one of them")
        try:
            with open(path, encoding="utf-8") as handle:
                content = handle.read()
        except OSError as error:
            raise SecretFileError(f"{key}: cannot read {path} ({error.strerror})") from None
        values[name] = content.removesuffix("\n")
        del values[key]
    return values


def drop_root(user: str) -> dict[str, str]:
    """Become ``user`` (its uid, gid and no supplementary groups) if this process is root; its
    ``HOME`` and ``USER`` for the command's environment (nothing if not root).

    Args:
        user: a user name of the system.
    """
    if os.geteuid() != 0:
        return {}
    try:
        entry = pwd.getpwnam(user)
    except KeyError:
        raise SecretFileError(f"user: no user {user!r} on this system") from None
    os.setgroups([])
    os.setgid(entry.pw_gid)
    os.setuid(entry.pw_uid)
    return {"HOME": entry.pw_dir, "USER": entry.pw_name}


def run_with_secrets(
    command: Sequence[str], user: str | None, directory: str = SECRETS_DIR
) -> NoReturn:
    """Replace this process by ``command``, its environment `resolved`, as ``user`` if given
    and this process is root.

    Args:
        command: the program and its arguments (looked up on ``PATH``).
        user: the user to run it as (None: this process's).
        directory: where the secrets are mounted.
    """
    if not command:
        raise SecretFileError("command: nothing to run")
    environment = resolved(os.environ, directory)
    if user is not None:
        environment |= drop_root(user)
    os.execvpe(command[0], list(command), environment)
