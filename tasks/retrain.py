"""The Prefect tasks of the re-training flow (`flows.retrain`): the champion (or the first
one, bootstrapped), what its gate can detect, the gate itself, the challenger's lineage and
the failure archive's update."""

from __future__ import annotations

from pathlib import Path

from prefect import get_run_logger, task
from prefect.artifacts import create_markdown_artifact
from prefect.cache_policies import NO_CACHE

from gc_lib.results.failure_archive import gate_scenarios as archive_scenarios
from gc_lib.results.promotion import power_statement
from schemas.archive import FailureArchive
from schemas.naming import artifact_key, registered_model_name
from schemas.promotion import GateDecision, PowerStatement, RetrainConfig
from tasks import archive_store, registry
from tasks.promotion import champion_failure_rate, evaluate_gate, move, promote


class NoChampion(ValueError):
    """Nothing registered to re-train from (one line, with the command that makes one)."""


def check_retrainable(request: RetrainConfig) -> None:
    """`NoChampion` (one line, with the command that trains one) when the model has neither a
    champion nor a registered version to make the first champion of."""
    name = registered_model_name(request.benchmark, request.method)
    if registry.alias_version(name, registry.CHAMPION) is None and not registry.versions(name):
        raise NoChampion(
            f"champion: {name} has no champion and no registered version to make one from; "
            f"train one first: gcurriculum train --benchmark {request.benchmark} --method "
            f"{request.method} --preset {request.preset}"
        )


@task(name="champion", cache_policy=NO_CACHE)
def champion_task(request: RetrainConfig) -> tuple[str, bool]:
    """The champion's version, and whether it was bootstrapped now: with no champion, the best
    registered version on validation becomes it (recorded as such, gated against nothing);
    with nothing registered, `NoChampion`."""
    name = registered_model_name(request.benchmark, request.method)
    champion = registry.alias_version(name, registry.CHAMPION)
    if champion is not None:
        return champion.version, False
    check_retrainable(request)
    best = registry.best_registered_version(name)
    assert best is not None
    rate = registry.recorded_rate(name, best.version, "validation_failure_rate")
    count = len(registry.versions(name))
    reason = (
        f"bootstrap: the best of {count} registered version(s) on validation "
        f"({'no validation rate' if rate is None else f'{100 * rate:.2f} % failures'}), "
        "not gated against a champion"
    )
    if not move(name, best, None, "bootstrap", reason):
        champion = registry.alias_version(name, registry.CHAMPION)
        assert champion is not None  # another process made one meanwhile: take it
        return champion.version, False
    registry.tag_version(name, best.version, {"bootstrapped": reason})
    get_run_logger().info("no champion yet: %s (%s)", best.uri, reason)
    return best.version, True


@task(name="gate-power", cache_policy=NO_CACHE)
def power_task(
    request: RetrainConfig, champion_version: str, archive: FailureArchive
) -> PowerStatement:
    """What the gate will be able to detect, stated before the challenger trains: on the
    held-out test, and on the archive less the champion's own test failures."""
    name = registered_model_name(request.benchmark, request.method)
    champion = registry.version_info(name, champion_version)
    played, _ = archive_scenarios(archive, [(champion.run_dir, champion.epoch)])
    statement = power_statement(champion_failure_rate(champion), request.gate, len(played))
    get_run_logger().info("before training: %s", statement.sentence())
    return statement


@task(name="champion-checkpoint", cache_policy=NO_CACHE)
def champion_checkpoint(request: RetrainConfig, version: str, scratch: str) -> str:
    """A checkpoint directory of the champion's policy."""
    name = registered_model_name(request.benchmark, request.method)
    return str(registry.policy_checkpoint(registry.version_info(name, version), Path(scratch)))


@task(name="gate", cache_policy=NO_CACHE)
def gate_task(
    request: RetrainConfig, champion_version: str, challenger_uri: str, archive: FailureArchive
) -> GateDecision:
    """The two tests on fresh scenarios and the archive, then the compare-and-swap move."""
    name = registered_model_name(request.benchmark, request.method)
    champion = registry.version_info(name, champion_version)
    challenger = registry.version_info(name, challenger_uri.rsplit("/", 1)[1])
    registry.tag_version(name, challenger.version, {"parent": champion.uri})
    decision = evaluate_gate(champion, challenger, request.gate, archive)
    decision = promote(name, decision, champion.version, challenger)
    create_markdown_artifact(
        key=artifact_key(f"retrain-{request.benchmark}-{request.method}"),
        markdown=decision.markdown(),
        description="Promotion gate: champion vs challenger",
    )
    get_run_logger().info("challenger %s %s: %s", challenger.uri, decision.verdict, decision.reason)
    return decision


@task(name="update-archive", cache_policy=NO_CACHE)
def update_archive(request: RetrainConfig, run_dir: str) -> int:
    archive = archive_store.add_runs(
        request.benchmark, [run_dir], request.archive_cap, request.archive_versions
    )
    return archive.version
