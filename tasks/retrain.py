"""The Prefect tasks of the re-training flow (`flows.retrain`): the champion's checkpoint, the
gate between champion and challenger, and the failure archive's update."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from prefect import get_run_logger, task
from prefect.artifacts import create_markdown_artifact
from prefect.cache_policies import NO_CACHE

from schemas.archive import FailureArchive
from schemas.naming import artifact_key, registered_model_name
from schemas.promotion import GateDecision, RetrainConfig
from tasks import archive_store, registry
from tasks.promotion import evaluate_pair, paired_scenarios, record_decision


@task(name="champion-checkpoint", cache_policy=NO_CACHE)
def champion_checkpoint(name: str, scratch: str) -> tuple[str | None, str | None]:
    """(champion version, its checkpoint directory), or (None, None)."""
    champion = registry.alias_version(name, registry.CHAMPION)
    if champion is None:
        return None, None
    return champion.version, str(registry.policy_checkpoint(champion, Path(scratch)))


@task(name="gate", cache_policy=NO_CACHE)
def gate_task(
    request: RetrainConfig,
    champion_version: str,
    challenger_uri: str,
    archive: FailureArchive,
    test_size: int,
    env_options: dict[str, Any],
) -> GateDecision:
    name = registered_model_name(request.benchmark, request.method)
    champion = registry.version_info(name, champion_version)
    challenger = registry.version_info(name, challenger_uri.rsplit("/", 1)[1])
    scenarios = paired_scenarios(request.benchmark, test_size, archive)
    decision = evaluate_pair(champion, challenger, scenarios, request.gate, env_options)
    if decision.promote:
        registry.set_champion(name, challenger.version)
    record_decision(decision, champion, challenger)
    create_markdown_artifact(
        key=artifact_key(f"retrain-{request.benchmark}-{request.method}"),
        markdown=decision.markdown(champion.uri, challenger.uri),
        description="Promotion gate: champion vs challenger",
    )
    get_run_logger().info(
        "challenger %s %s: %s",
        challenger.uri,
        "promoted" if decision.promote else "rejected",
        decision.reason,
    )
    return decision


@task(name="update-archive", cache_policy=NO_CACHE)
def update_archive(request: RetrainConfig, run_dir: str) -> int:
    return archive_store.add_runs(request.benchmark, [run_dir], request.archive_cap).version
