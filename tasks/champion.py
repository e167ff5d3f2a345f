"""The ``champion`` alias of a registered model: how it moves and what it remembers.

- Moves are compare-and-swap (`move_champion`): under the model's lock, the champion is re-read
  and the move made only if it is still the one the decision faced.
- Every move of ``champion`` (a gate's, a bootstrap's, a hand promote or rollback), and every
  decision that did not move it, is one run of the experiment ``<model>-champion``: who, when,
  why, from which version to which (`champion_history`). A rollback goes to the version before
  the current champion in that history, never back and forth (`rollback_target`).
"""

from __future__ import annotations

import getpass
import socket
from datetime import UTC, datetime

from schemas.promotion import ChampionMove
from tasks.locks import lock
from tasks.registry import CHAMPION, PREVIOUS, alias_version
from tasks.tracking import client, experiment_id


def move_champion(name: str, version: str, expected: str | None) -> bool:
    """Compare-and-swap of ``champion``: under the model's lock, point it at ``version`` (the
    former champion becomes ``previous-champion``) only if it is still ``expected`` (None: no
    champion). False, and nothing moved, if another move came first."""
    with lock(f"{name}@{CHAMPION}"):
        current = alias_version(name, CHAMPION)
        if (None if current is None else current.version) != expected:
            return False
        mlflow_client = client()
        if current is not None and current.version != version:
            mlflow_client.set_registered_model_alias(name, PREVIOUS, current.version)
        mlflow_client.set_registered_model_alias(name, CHAMPION, version)
        return True


def _history_experiment(name: str) -> str:
    note = f"Every move of {name}'s champion alias: one run each (who, when, why)."
    return experiment_id(client(), f"{name}-champion", note)


def record_move(
    name: str, move: ChampionMove, metrics: dict[str, float] | None = None, text: str = ""
) -> None:
    """Append ``move`` to the model's champion history (a run of ``<name>-champion``)."""
    mlflow_client = client()
    run = mlflow_client.create_run(
        _history_experiment(name),
        run_name=f"{move.action} {move.champion_after or 'none'}",
        tags={f"move.{key}": str(value) for key, value in move.model_dump().items()},
    )
    for key, value in (metrics or {}).items():
        mlflow_client.log_metric(run.info.run_id, key, value)
    if text:
        mlflow_client.log_text(run.info.run_id, text, "decision.md")
    mlflow_client.set_terminated(run.info.run_id)


def champion_history(name: str) -> list[ChampionMove]:
    """Every recorded move of the champion, oldest first."""
    mlflow_client = client()
    found = mlflow_client.get_experiment_by_name(f"{name}-champion")
    if found is None:
        return []
    runs = mlflow_client.search_runs([found.experiment_id], order_by=["attributes.start_time ASC"])
    moves = []
    for run in runs:
        fields = {k[5:]: v for k, v in run.data.tags.items() if k.startswith("move.")}
        for key in ("champion_before", "champion_after"):
            fields[key] = None if fields.get(key) in (None, "None") else fields[key]
        moves.append(ChampionMove.model_validate(fields))
    return moves


def champion_stack(name: str) -> list[str]:
    """The champions in force, oldest first: each promotion (gate, bootstrap, hand) pushes its
    version, each rollback pops one; the last is the champion."""
    stack: list[str] = []
    for move in champion_history(name):
        if move.champion_after is None:
            continue
        if move.action == "rollback":
            if stack:
                stack.pop()
        else:
            stack.append(move.champion_after)
    return stack


def rollback_target(name: str) -> str | None:
    """The version a rollback returns to: the one before the current champion in the
    champion history (None: there is none)."""
    stack = champion_stack(name)
    return stack[-2].rsplit("/", 1)[1] if len(stack) >= 2 else None


def who() -> str:
    """user@host, for the champion history."""
    return f"{getpass.getuser()}@{socket.gethostname()}"


def now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")
