"""Champion against challenger: the paired evaluation, the gate, and where the decision is
recorded (aliases and version tags in the registry, tags and metrics on the challenger's MLflow
run, a Prefect markdown artifact). Used by the ``retrain`` flow and by ``gcurriculum promote`` /
``rollback``.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Any

from mlflow.entities import Metric

from gc_lib.results.promotion import decide, paired_evaluation
from gc_lib.rl.agents import load_policy_file
from gc_lib.rl.evaluation import play
from gc_lib.rl.policies import SB3Policy
from gc_lib.rl.scenarios import held_out_scenarios
from schemas import Genome
from schemas.archive import FailureArchive
from schemas.promotion import GateConfig, GateDecision
from tasks import registry
from tasks.tracking import client


def paired_scenarios(benchmark: str, test_size: int, archive: FailureArchive) -> list[Genome]:
    """The held-out test set, then the archive's scenarios not already in it."""
    test = held_out_scenarios(benchmark, test_size)
    seen = {(g.seed, g.genes) for g in test}
    extra = [g for g in archive.scenarios if (g.seed, g.genes) not in seen]
    return test + extra


def evaluate_pair(
    champion: registry.VersionInfo,
    challenger: registry.VersionInfo,
    scenarios: list[Genome],
    gate: GateConfig,
    env_options: dict[str, Any] | None = None,
) -> GateDecision:
    """Both versions' policies on ``scenarios`` (deterministic actions), then the gate.

    ``env_options`` None: the environment the challenger was registered with."""
    benchmark = challenger.benchmark
    if champion.benchmark != benchmark:
        raise registry.RegistryError(
            f"champion: {champion.uri} was trained on {champion.benchmark}, the challenger "
            f"{challenger.uri} on {benchmark}"
        )
    options = dict(challenger.env_options if env_options is None else env_options)
    with tempfile.TemporaryDirectory() as tmp:
        policies = [
            SB3Policy(load_policy_file(registry.policy_checkpoint(v, Path(tmp)) / "policy.zip"))
            for v in (champion, challenger)
        ]
    champion_results, challenger_results = play(
        benchmark, [(policy, scenarios) for policy in policies], options
    )
    return decide(paired_evaluation(champion_results, challenger_results), gate)


def record_decision(
    decision: GateDecision, champion: registry.VersionInfo, challenger: registry.VersionInfo
) -> None:
    """Version tags and run tags/metrics of the decision (on the challenger)."""
    verdict = "promoted" if decision.promote else "rejected"
    registry.tag_version(
        challenger.name,
        challenger.version,
        {
            "gate": verdict,
            "gate_p_value": f"{decision.p_value:.6g}",
            "gate_champion": champion.version,
        },
    )
    p = decision.paired
    mlflow_client = client()
    mlflow_client.set_tag(challenger.run_id, "gate_decision", verdict)
    mlflow_client.set_tag(challenger.run_id, "gate_reason", decision.reason)
    mlflow_client.set_tag(challenger.run_id, "gate_champion", champion.uri)
    now = int(time.time() * 1000)
    values = {
        "gate_p_value": decision.p_value,
        "gate_scenarios": p.scenarios,
        "gate_champion_failure_rate": p.champion_failure_rate,
        "gate_challenger_failure_rate": p.challenger_failure_rate,
        "gate_only_champion_fails": p.only_champion_fails,
        "gate_only_challenger_fails": p.only_challenger_fails,
        "gate_champion_reward": p.champion_reward,
        "gate_challenger_reward": p.challenger_reward,
    }
    mlflow_client.log_batch(
        challenger.run_id, metrics=[Metric(k, float(v), now, 0) for k, v in values.items()]
    )
