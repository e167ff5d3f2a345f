"""Champion against challenger: the gate's two paired evaluations, its decision, the
compare-and-swap move of the alias, and where all of it is recorded (version tags, the
challenger run's tags and metrics, the model's champion history). Used by the ``retrain``
flow and by ``gcurriculum promote`` / ``rollback``.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Any

from mlflow.entities import Metric

from gc_lib.results.failure_archive import gate_scenarios as archive_scenarios
from gc_lib.results.promotion import decide, paired_evaluation, power_statement
from gc_lib.rl.agents import load_policy_file
from gc_lib.rl.checkpoint_files import POLICY_FILE
from gc_lib.rl.evaluation import play
from gc_lib.rl.policies import SB3Policy
from gc_lib.rl.scenarios import gate_scenarios
from schemas import metrics as M
from schemas.archive import FailureArchive
from schemas.promotion import ChampionAction, ChampionMove, GateConfig, GateDecision
from tasks import registry
from tasks.champion import move_champion, now, record_move, rollback_target, who
from tasks.tracking import client


def champion_failure_rate(champion: registry.VersionInfo) -> float | None:
    """The champion's recorded test failure rate (its registration's, or its last gate's)."""
    return registry.recorded_rate(champion.name, champion.version, "test_failure_rate")


def evaluate_gate(
    champion: registry.VersionInfo,
    challenger: registry.VersionInfo,
    gate: GateConfig,
    archive: FailureArchive,
    stream: int | None = None,
    env_options: dict[str, Any] | None = None,
) -> GateDecision:
    """Both versions' deterministic policies on the gate's fresh held-out scenarios (stream
    ``stream``, default: the challenger's version number) and on the archive less the two
    policies' own test failures (`archive_scenarios`), then the two tests. ``env_options``
    None: the environment the challenger was registered with."""
    benchmark = challenger.benchmark
    if champion.benchmark != benchmark:
        raise registry.RegistryError(
            f"champion: {champion.uri} was trained on {champion.benchmark}, the challenger "
            f"{challenger.uri} on {benchmark}"
        )
    options = dict(challenger.env_options if env_options is None else env_options)
    stream = int(challenger.version) if stream is None else stream
    archived, left_out = archive_scenarios(
        archive, [(v.run_dir, v.epoch) for v in (champion, challenger)]
    )
    power = power_statement(champion_failure_rate(champion), gate, len(archived))
    held_out = gate_scenarios(benchmark, stream, power.scenarios)
    with tempfile.TemporaryDirectory() as tmp:
        policies = [
            SB3Policy(load_policy_file(registry.policy_checkpoint(v, Path(tmp)) / POLICY_FILE))
            for v in (champion, challenger)
        ]
    jobs = [(policy, scenarios) for scenarios in (held_out, archived) for policy in policies]
    played = play(benchmark, jobs, options)
    archive_paired = paired_evaluation(played[2], played[3]) if archived else None
    return decide(
        paired_evaluation(played[0], played[1]),
        archive_paired,
        gate,
        champion=champion.uri,
        challenger=challenger.uri,
        stream=stream,
        archive_version=archive.version,
        power=power,
        archive_left_out=left_out,
    )


def record_decision(decision: GateDecision, challenger: registry.VersionInfo) -> None:
    """The decision on the challenger: version tags (``gate`` ...) and its run's tags and
    ``gate/*`` metrics. The champion's tags are not touched."""
    tags = {
        "gate": decision.verdict,
        "gate_p_value": f"{decision.test.p_value:.6g}",
        "gate_stream": str(decision.stream),
        "gate_archive_version": str(decision.archive_version),
        "gate_champion": decision.champion,
        "test_failure_rate": f"{decision.test.paired.challenger_failure_rate:.6g}",
    }
    if decision.archive is not None:
        tags["gate_archive_p_value"] = f"{decision.archive.p_value:.6g}"
        tags["gate_archive_binding"] = str(decision.archive.binding).lower()
    registry.tag_version(challenger.name, challenger.version, tags)
    mlflow_client = client()
    mlflow_client.set_tag(challenger.run_id, "gate_decision", decision.verdict)
    mlflow_client.set_tag(challenger.run_id, "gate_reason", decision.reason[:4000])
    mlflow_client.set_tag(challenger.run_id, "gate_champion", decision.champion)
    stamp = int(time.time() * 1000)
    mlflow_client.log_batch(
        challenger.run_id,
        metrics=[Metric(k, float(v), stamp, 0) for k, v in gate_metrics(decision).items()],
    )


def gate_metrics(decision: GateDecision) -> dict[str, float]:
    test = decision.test.paired
    values = {
        f"{M.GATE_PREFIX}p_value": decision.test.p_value,
        f"{M.GATE_PREFIX}scenarios": float(test.scenarios),
        f"{M.GATE_PREFIX}champion_failure_rate": test.champion_failure_rate,
        f"{M.GATE_PREFIX}challenger_failure_rate": test.challenger_failure_rate,
        f"{M.GATE_PREFIX}only_champion_fails": float(test.only_champion_fails),
        f"{M.GATE_PREFIX}only_challenger_fails": float(test.only_challenger_fails),
        f"{M.GATE_PREFIX}champion_reward": test.champion_reward,
        f"{M.GATE_PREFIX}challenger_reward": test.challenger_reward,
        f"{M.GATE_PREFIX}stream": float(decision.stream),
        f"{M.GATE_PREFIX}archive_version": float(decision.archive_version),
    }
    if decision.archive is not None:
        values[f"{M.GATE_PREFIX}archive_p_value"] = decision.archive.p_value
        values[f"{M.GATE_PREFIX}archive_scenarios"] = float(decision.archive.paired.scenarios)
        values[f"{M.GATE_PREFIX}archive_margin"] = decision.gate.archive_margin
    values[f"{M.GATE_PREFIX}archive_left_out"] = float(decision.archive_left_out)
    if decision.power.detectable_drop is not None:
        values[f"{M.GATE_PREFIX}detectable_drop"] = decision.power.detectable_drop
    return values


def move(
    name: str,
    target: registry.VersionInfo,
    expected: str | None,
    action: ChampionAction,
    reason: str,
    decision: GateDecision | None = None,
) -> bool:
    """Move ``champion`` to ``target`` if it is still ``expected`` (compare-and-swap), and
    append the move, or its failure to happen (``champion_after`` None), to the champion
    history. Whether it moved."""
    moved = move_champion(name, target.version, expected)
    before = None if expected is None else f"models:/{name}/{expected}"
    history = ChampionMove(
        action=action,
        champion_before=before,
        champion_after=target.uri if moved else None,
        who=who(),
        when=now(),
        reason=reason if moved else f"stale: the champion was no longer {before}; {reason}",
    )
    metrics = gate_metrics(decision) if decision is not None else None
    record_move(name, history, metrics, decision.markdown() if decision else "")
    if moved and action in ("manual-promote", "rollback"):
        registry.tag_version(
            name,
            target.version,
            {f"{action}_at": history.when, f"{action}_by": history.who, f"{action}_reason": reason},
        )
    return moved


def promote(
    name: str, decision: GateDecision, champion: str, challenger: registry.VersionInfo
) -> GateDecision:
    """A gate's decision carried out: a promotion moves the alias only if ``champion`` is still
    the champion, else the decision becomes ``stale``. The decision as recorded."""
    if decision.promote and not move(name, challenger, champion, "gate", decision.reason, decision):
        decision = decision.model_copy(update={"verdict": "stale"})
    elif not decision.promote:
        record_move(
            name,
            ChampionMove(
                action="gate",
                champion_before=f"models:/{name}/{champion}",
                champion_after=None,
                who=who(),
                when=now(),
                reason=decision.reason,
            ),
            gate_metrics(decision),
            decision.markdown(),
        )
    record_decision(decision, challenger)
    return decision


def manual_target(
    name: str, benchmark: str, version: str | None
) -> tuple[registry.VersionInfo, registry.VersionInfo]:
    """(champion, target) of a hand move: ``version``, or (None) the rollback target, the
    version before the champion in the champion history. `RegistryError` (one line) when
    there is no champion, no such version, a version of another benchmark, or the champion
    itself."""
    champion = registry.alias_version(name, registry.CHAMPION)
    if champion is None:
        raise registry.RegistryError(f"champion: model {name!r} has no champion yet")
    if version is None:
        previous = rollback_target(name)
        if previous is None:
            raise registry.RegistryError(
                f"rollback: {name}'s champion history has no champion before {champion.uri}"
            )
        version = previous
    target = registry.version_info(name, version)
    if target.benchmark != benchmark:
        raise registry.RegistryError(
            f"version: {target.uri} was trained on {target.benchmark}, not {benchmark}"
        )
    if target.version == champion.version:
        raise registry.RegistryError(f"version: {target.uri} is already the champion")
    return champion, target
