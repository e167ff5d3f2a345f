"""The server stack: PostgreSQL, the Prefect server (API auth) and the MLflow tracking server
(basic auth) on it, and a process worker, all on 127.0.0.1; run without Docker by ``gcurriculum
stack up`` (`stack`), or in containers from docker/compose.yaml (`compose`), both from one
description of the services (`services`). Secrets live in 0600 files and in each service's own
environment (`credentials`), never on a command line; each service has its own PostgreSQL role
(`postgres`); processes are recorded and signalled safely (`processes`)."""

from stack.stack import Stack, StackError

__all__ = ["Stack", "StackError"]
