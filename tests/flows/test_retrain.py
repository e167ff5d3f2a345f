"""Re-training: warm start, the retrain flow's aliases, tags and failure archive, the gate on
registered policies, and the hand-moved alias commands."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
from mlflow import MlflowClient

from flows.genetic_curriculum import genetic_curriculum
from flows.retrain import retrain
from gc_lib.results.failure_archive import run_failures
from gc_lib.results.run_store import RunStore
from gc_lib.rl.agents import load_agent
from gc_lib.rl.scenarios import gate_scenarios
from schemas.archive import FailureArchive
from schemas.presets import build_config
from schemas.promotion import GateConfig, RetrainConfig
from tasks import archive_store, registry, tracking
from tasks.champion import champion_history, rollback_target
from tasks.promotion import evaluate_gate, manual_target, move, promote
from tasks.retrain import NoChampion
from tests.agent_state import BACKENDS, optimiser_steps, same_weights
from tests.cli import Invocation, invoke_cli, run_cli


@pytest.mark.parametrize("backend", BACKENDS)
def test_warm_start_continues_steps_optimiser_and_buffer(mlflow_store: Path, backend: str) -> None:
    overrides = {"epochs": 1, "agent.backend": backend}
    one = build_config("lunar-lander", "smoke", method="base", overrides=overrides)
    genetic_curriculum(one, str(mlflow_store / "a"), register_model=False)
    source = RunStore(mlflow_store / "a").epoch_dir(1)
    warm = one.model_copy(update={"init_from": str(source), "seed": 1})
    genetic_curriculum(warm, str(mlflow_store / "b"), register_model=False)
    store = RunStore(mlflow_store / "b")
    before = load_agent(one.agent, source, with_buffer=True)
    start = load_agent(one.agent, store.epoch_dir(0), with_buffer=True)
    assert start.num_timesteps == before.num_timesteps == 300
    assert start.replay_buffer.size() == before.replay_buffer.size() == 300
    assert same_weights(start, before)
    assert optimiser_steps(start) == optimiser_steps(before) == 200  # learning from step 100
    after = load_agent(one.agent, store.epoch_dir(1), with_buffer=True)
    assert store.read_manifest().epochs[0].train.total_steps == after.num_timesteps == 600
    assert after.replay_buffer.size() == 600 and optimiser_steps(after) == 500
    # the record names what was loaded: the epoch directory, its run, its config
    a = RunStore(mlflow_store / "a").read_manifest()
    record = store.read_manifest().warm_start
    assert record is not None and record.source == str(source.resolve())
    assert (record.mlflow_run_id, record.config_hash, record.epoch) == (
        a.mlflow_run_id,
        one.config_hash(),
        1,
    )
    assert record.carried == "policy, optimisers and replay buffer"
    tags = MlflowClient(tracking.tracking_uri()).get_run(store.read_manifest().mlflow_run_id)
    assert tags.data.tags["warm_start.mlflow_run_id"] == a.mlflow_run_id
    assert tags.data.tags["warm_start.source"] == str(source.resolve())
    other = "sb3" if backend == "sbx" else "sbx"
    mismatched = warm.model_copy(update={"agent": one.agent.model_copy(update={"backend": other})})
    with pytest.raises(ValueError, match=f"holds a {backend} sac policy; this run trains {other}"):
        genetic_curriculum(mismatched, str(mlflow_store / "c"), register_model=False)
    wider = warm.model_copy(update={"agent": one.agent.model_copy(update={"net_arch": [32, 32]})})
    with pytest.raises(ValueError, match=r"holds \[16, 16\] networks; this run's agent.net_arch"):
        genetic_curriculum(wider, str(mlflow_store / "d"), register_model=False)
    assert not (mlflow_store / "c").exists() and not (mlflow_store / "d").exists()


def _retrain_request(mlflow_store: Path, **gate) -> RetrainConfig:
    return RetrainConfig(
        benchmark="lunar-lander",
        preset="smoke",
        epochs=1,
        runs_root=str(mlflow_store / "runs"),
        gate=GateConfig(test_size=40, **gate),
    )


def test_retrain_refuses_without_anything_registered(mlflow_store: Path) -> None:
    with pytest.raises(
        NoChampion, match=r"no champion and no registered version .* gcurriculum train"
    ):
        retrain(_retrain_request(mlflow_store))
    assert not (mlflow_store / "runs").exists()


def test_retrain_bootstraps_gates_grows_the_archive_and_keeps_lineage(mlflow_store: Path) -> None:
    """Three re-trainings after one ordinary run: the first champion is that run's version
    (bootstrapped, recorded as such); each challenger faces the champion on fresh scenarios of
    its own stream and the archive; a hand promotion in between makes the chain three deep."""
    name = "gcurriculum-lunar-lander-gc"
    config = build_config("lunar-lander", "smoke", method="gc", overrides={"epochs": 1})
    genetic_curriculum(config, str(mlflow_store / "first"))
    request = _retrain_request(mlflow_store)
    first = retrain(request)
    assert first.bootstrapped and first.champion_before == f"models:/{name}/1"
    assert first.challenger == f"models:/{name}/2" and first.decision.stream == 2
    assert first.decision.power.scenarios == 40 and first.decision.test.paired.scenarios == 40
    assert (first.archive_version_used, first.archive_version) == (0, 1)
    assert first.decision.archive is None  # the archive was empty for the first gate
    manifest = RunStore(first.run_dir).read_manifest()
    assert manifest.config.init_from is not None
    assert manifest.epochs[0].train.total_steps == 600  # warm-started from the champion
    client = MlflowClient(tracking.tracking_uri())
    version = client.get_model_version(name, "2")
    assert version.tags["gate"] == first.decision.verdict
    assert version.tags["gate_stream"] == "2" and version.tags["parent"] == f"models:/{name}/1"
    assert len(version.tags["config_hash"]) == 16 and version.tags["git_commit"]
    assert version.tags["curricula"] == f"runs:/{version.run_id}/curricula"
    run = client.get_run(version.run_id)
    assert run.data.tags["gate_decision"] == first.decision.verdict
    assert run.data.metrics["gate/p_value"] == first.decision.test.p_value
    # a hand promotion of the challenger, recorded with who and why
    champion, target = manual_target(name, "lunar-lander", "2")
    assert move(name, target, champion.version, "manual-promote", "checked by hand")
    tags = client.get_model_version(name, "2").tags
    assert tags["manual-promote_reason"] == "checked by hand" and tags["gate"] in (
        "rejected",
        "promoted",
    )  # the gate's own tags are kept
    second = retrain(request)
    assert second.champion_before == f"models:/{name}/2" and not second.bootstrapped
    assert second.decision.archive is not None and second.decision.archive_version == 1
    # archive version 1 is the first challenger's failures; now the champion, it fails its
    # own epoch's test failures by construction: they are not played
    first_failures = FailureArchive(benchmark="lunar-lander").add(
        run_failures(RunStore(first.run_dir))
    )
    epoch = registry.version_info(name, "2").epoch
    own = [e for e in first_failures.entries if e.kind == "test" and e.epoch == epoch]
    assert own and second.decision.archive_left_out == len(own)
    played = second.decision.archive.paired.scenarios
    assert played == len(first_failures.entries) - len(own)
    assert second.decision.power.archive_scenarios == played
    assert not second.decision.archive.binding  # fewer than 100 scenarios: it only warns
    assert second.decision.stream == 3  # a stream of its own
    held_out = {g.seed for g in gate_scenarios("lunar-lander", 2, 40)}
    assert not held_out & {g.seed for g in gate_scenarios("lunar-lander", 3, 40)}
    champion, target = manual_target(name, "lunar-lander", "3")
    assert move(name, target, champion.version, "manual-promote", "again")
    third = retrain(request)
    chain = [tags["version"] for tags in registry.lineage(name, third.challenger.rsplit("/")[-1])]
    assert chain == ["4", "3", "2", "1"]
    assert registry.lineage(name, "1")[0]["parent"] == "from scratch"
    moves = champion_history(name)
    assert [m.action for m in moves[:3]] == ["bootstrap", "gate", "manual-promote"]
    assert moves[0].reason.startswith("bootstrap: the best of 1 registered version(s)")
    archive = archive_store.load_archive("lunar-lander")
    assert archive.version == third.archive_version == 3
    assert len({e.key for e in archive.entries}) == len(archive.entries)  # deduplicated


def test_a_hand_move_while_a_gate_runs_makes_its_decision_stale(mlflow_store: Path) -> None:
    name = "gcurriculum-lunar-lander-gc"
    for run in ("a", "b", "c"):
        config = build_config("lunar-lander", "smoke", method="gc", overrides={"epochs": 1})
        genetic_curriculum(config, str(mlflow_store / run))
    v1, v2, v3 = (registry.version_info(name, v) for v in ("1", "2", "3"))
    assert move(name, v1, None, "bootstrap", "test")
    archive = archive_store.load_archive("lunar-lander")
    decision = evaluate_gate(v1, v2, GateConfig(test_size=20, alpha=0.999999), archive)
    forced = decision.model_copy(update={"verdict": "promoted"})
    # meanwhile someone promotes version 3 by hand
    assert move(name, v3, "1", "manual-promote", "hotfix")
    recorded = promote(name, forced, v1.version, v2)
    assert recorded.verdict == "stale"
    assert registry.alias_version(name, "champion").version == "3"  # nothing moved
    client = MlflowClient(tracking.tracking_uri())
    assert client.get_model_version(name, "2").tags["gate"] == "stale"
    assert champion_history(name)[-1].champion_after is None


def test_rollback_walks_the_champion_history_back(mlflow_store: Path) -> None:
    name = "gcurriculum-lunar-lander-gc"
    for run in ("a", "b", "c"):
        config = build_config("lunar-lander", "smoke", method="gc", overrides={"epochs": 1})
        genetic_curriculum(config, str(mlflow_store / run), register_model=True)
    v1, v2, v3 = (registry.version_info(name, v) for v in ("1", "2", "3"))
    assert move(name, v1, None, "bootstrap", "start")
    assert move(name, v2, "1", "manual-promote", "better")
    assert move(name, v3, "2", "manual-promote", "better still")
    assert rollback_target(name) == "2"
    champion, target = manual_target(name, "lunar-lander", None)
    assert (champion.version, target.version) == ("3", "2")
    assert move(name, target, "3", "rollback", "3 regressed in production")
    assert rollback_target(name) == "1"  # not back to 3
    champion, target = manual_target(name, "lunar-lander", None)
    assert move(name, target, "2", "rollback", "2 too")
    with pytest.raises(registry.RegistryError, match="no champion before"):
        manual_target(name, "lunar-lander", None)


def _cli(*args: str, cwd: Path) -> Invocation:
    return invoke_cli(*args, cwd=cwd, tracking=cwd / "mlflow.db")


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["retrain", "--alpha", "1.5"], "error: alpha: Input should be less than 1"),
        (["retrain", "--alpha", "0"], "error: alpha: Input should be greater than 0"),
        (["retrain", "--method", "magic"], "error: method: unknown method 'magic'"),
        (["retrain", "--archive-alpha", "2"], "error: archive_alpha: Input should be less than 1"),
        (["retrain", "--archive-margin", "0"], "error: archive_margin: Input should be greater"),
        (["retrain", "--archive-min-size", "0"], "error: archive_min_size: Input should be"),
        (["retrain"], "error: champion: gcurriculum-lunar-lander-gc has no champion and no"),
        (["rollback", "--reason", "x"], "error: champion: model 'gcurriculum-lunar-lander-gc' has"),
        (["promote", "3", "--reason", "x", "--benchmark", "pong"], "error: benchmark: unknown"),
        (["promote", "3", "--reason", " "], "error: reason: say why the champion moves"),
        (["lineage", "no-such-model@champion"], "error: model: 'no-such-model' has no alias"),
        (["archive", "export", "--out", "a.json"], "error: benchmark: the lunar-lander failure"),
    ],
)
def test_bad_retrain_input_is_one_line_and_moves_nothing(tmp_path, args, message) -> None:
    _one_line_and_nothing_moved(_cli(*args, cwd=tmp_path), message, tmp_path)


def test_bad_retrain_input_from_a_real_process_is_one_line(tmp_path) -> None:
    """The same in a real process, where MLflow's own logging would show."""
    result = run_cli("retrain", cwd=tmp_path, tracking=tmp_path / "mlflow.db")
    message = "error: champion: gcurriculum-lunar-lander-gc has no champion and no"
    _one_line_and_nothing_moved(result, message, tmp_path)


def _one_line_and_nothing_moved(
    result: Invocation | subprocess.CompletedProcess[str], message: str, tmp_path: Path
) -> None:
    assert result.returncode == 2, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith(message), result.stderr
    assert not (tmp_path / "runs").exists() and not (tmp_path / "a.json").exists()
