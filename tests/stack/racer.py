"""Two processes racing on the stack (tests/stack/test_stack.py), each this script (the
client environment is the stack's), and what the test makes and reads back in its own process
(`setup`: a model of VERSIONS versions, champion 1; `check`: the lunar-lander archive and the
servers' locks):

    python racer.py race NAME FIRST ROUNDS MODEL LAST START

``race``: from time START on, rounds of one archive update (one entry, held-out scenarios
FIRST..., ROUNDS of them) and one champion move one version up, a compare-and-swap from the
version it read, until the champion is LAST; prints the versions it moved from.
"""

from __future__ import annotations

import json
import sys
import time

from mlflow import MlflowClient
from prefect import get_client

from gc_lib.rl.scenarios import held_out_scenarios
from schemas.archive import ArchiveEntry
from tasks.archive_store import add_entries, load_archive
from tasks.champion import move_champion
from tasks.registry import CHAMPION, alias_version
from tasks.tracking_client import client


def setup(model: str, versions: int) -> None:
    mlflow_client: MlflowClient = client()
    experiment = mlflow_client.create_experiment(f"{model}-runs")
    run = mlflow_client.create_run(experiment)
    mlflow_client.create_registered_model(model)
    for _ in range(versions):
        mlflow_client.create_model_version(model, f"runs:/{run.info.run_id}/m", run.info.run_id)
    mlflow_client.set_registered_model_alias(model, CHAMPION, "1")


def race(name: str, first: int, rounds: int, model: str, last: int, start: float) -> None:
    scenarios = held_out_scenarios("lunar-lander", first + rounds)[first:]
    time.sleep(max(0.0, start - time.time()))  # both racers begin at the same moment
    moves = []
    for index, scenario in enumerate([*scenarios, *[None] * (last - 1)]):
        if scenario is not None:
            entry = ArchiveEntry(scenario=scenario, source=name, epoch=index, kind="test")
            add_entries("lunar-lander", [entry], note=f"{name} {index}")
        current = alias_version(model, CHAMPION)
        assert current is not None
        if int(current.version) >= last:
            if scenario is None:
                break
            continue
        if move_champion(model, str(int(current.version) + 1), current.version):
            moves.append(int(current.version))
    print(json.dumps({"moved_from": moves}))


def check() -> dict[str, object]:
    archive = load_archive("lunar-lander")
    with get_client(sync_client=True) as prefect:
        limits = [limit.name for limit in prefect.read_global_concurrency_limits(limit=100)]
    return {
        "version": archive.version,
        "sources": sorted(e.source for e in archive.entries),
        "locks": sorted(n for n in limits if n.startswith("gcurriculum-lock-")),
    }


if __name__ == "__main__":
    args = sys.argv[2:]
    race(args[0], int(args[1]), int(args[2]), args[3], int(args[4]), float(args[5]))
