"""Re-training: warm start, the retrain flow's aliases, tags and failure archive, the gate on
registered policies, and the hand-moved alias commands."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from mlflow import MlflowClient
from stable_baselines3.common.vec_env import DummyVecEnv

from flows.genetic_curriculum import genetic_curriculum
from flows.retrain import retrain
from gc_lib.benchmarks import make_env
from gc_lib.results.run_store import RunStore
from gc_lib.rl.agents import load_agent, make_agent, save_checkpoint
from gc_lib.rl.scenarios import held_out_scenarios
from schemas.archive import ArchiveEntry, FailureArchive
from schemas.presets import build_config
from schemas.promotion import GateConfig, RetrainConfig
from tasks import archive_store, registry, tracking
from tasks.promotion import evaluate_pair, record_decision
from tests.agent_state import BACKENDS, optimiser_steps, same_weights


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
    other = "sb3" if backend == "sbx" else "sbx"
    mismatched = warm.model_copy(update={"agent": one.agent.model_copy(update={"backend": other})})
    with pytest.raises(ValueError, match=f"holds a {backend} sac policy; this run trains {other}"):
        genetic_curriculum(mismatched, str(mlflow_store / "c"), register_model=False)


def test_retrain_makes_a_champion_then_gates_and_grows_the_archive(mlflow_store: Path) -> None:
    request = RetrainConfig(
        benchmark="lunar-lander", preset="smoke", epochs=1, runs_root=str(mlflow_store / "runs")
    )
    first = retrain(request)
    name = "gcurriculum-lunar-lander-gc"
    assert first.decision is None and first.champion_after == f"models:/{name}/1"
    assert (first.archive_version_used, first.archive_version) == (0, 1)
    second = retrain(request)
    assert (
        second.champion_before == f"models:/{name}/1" and second.challenger == f"models:/{name}/2"
    )
    manifest = RunStore(second.run_dir).read_manifest()
    assert manifest.config.seed == 1 and manifest.config.init_from is not None
    assert manifest.epochs[0].train.total_steps == 600  # warm-started from the champion
    decision = second.decision
    assert decision is not None and not decision.promote  # both untrained: no discordant pair
    assert decision.paired.scenarios > 8  # the test set and the archive of version 1
    client = MlflowClient(tracking.tracking_uri())
    assert str(client.get_model_version_by_alias(name, "champion").version) == "1"
    version = client.get_model_version(name, "2")
    assert version.tags["gate"] == "rejected" and version.tags["benchmark"] == "lunar-lander"
    run = client.get_run(version.run_id)
    assert run.data.tags["gate_decision"] == "rejected"
    assert run.data.metrics["gate_p_value"] == decision.p_value == 1.0
    archive = archive_store.load_archive("lunar-lander")
    assert archive.version == second.archive_version == 2
    keys = [e.key for e in archive.entries]
    assert len(keys) == len(set(keys))  # deduplicated
    assert {e.source for e in archive.entries} == {first.run_dir, second.run_dir}
    again = archive_store.add_runs("lunar-lander", [second.run_dir])
    assert again.version == 2  # nothing new: no new version


def test_archive_dedupes_and_caps_newest_first() -> None:
    genomes = [held_out_scenarios("lunar-lander", 5)[i] for i in range(5)]
    entries = [ArchiveEntry(scenario=g, source="r", epoch=1, kind="test") for g in genomes]
    archive = FailureArchive(benchmark="lunar-lander", cap=3).add(entries[:2])
    assert archive.version == 1 and len(archive.entries) == 2
    archive = archive.add(entries)  # 2 known, 3 new; cap 3 keeps the newest
    assert archive.version == 2 and archive.scenarios == genomes[2:]
    assert archive.add(entries[2:]) is archive
    curriculum = archive.as_curriculum()
    assert curriculum.genomes == curriculum.realised == genomes[2:]


def _constant_td3(action: float, run_dir: Path, config) -> tuple[str, str]:
    """A registered Hopper policy (SB3) that always applies ``action`` to every joint."""
    model = make_agent(config.agent, DummyVecEnv([lambda: make_env("hopper")]), seed=0)
    last = [m for m in model.actor.mu if isinstance(m, torch.nn.Linear)][-1]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.fill_(math.atanh(np.clip(action, -0.999, 0.999)))
    directory = run_dir / "epochs" / "0000"
    save_checkpoint(model, directory, with_buffer=False)
    run_id = tracking.start_run(config, run_dir)
    obs = np.zeros((2, 11), dtype=np.float32)
    uri = registry.log_policy_model(run_id, directory / "policy.zip", config, obs, epoch=0)
    return run_id, uri.rsplit("/", 1)[1]


def test_the_gate_on_registered_policies_moves_the_aliases(mlflow_store: Path) -> None:
    """Standing still keeps the payload up for 150 steps; full reverse torque drops it."""
    config = build_config("hopper", "smoke", method="gc", overrides={"agent.backend": "sb3"})
    _, falls = _constant_td3(-1.0, mlflow_store / "falls", config)
    _, stands = _constant_td3(0.0, mlflow_store / "stands", config)
    name = "gcurriculum-hopper-gc"
    assert (
        registry.log_policy_model(  # idempotent: the same run and epoch, the same version
            registry.version_info(name, falls).run_id,
            mlflow_store / "falls" / "epochs" / "0000" / "policy.zip",
            config,
            np.zeros((2, 11), dtype=np.float32),
            epoch=0,
        )
        == f"models:/{name}/{falls}"
    )
    registry.set_champion(name, falls)
    scenarios = held_out_scenarios("hopper", 20)
    champion, challenger = registry.version_info(name, falls), registry.version_info(name, stands)
    decision = evaluate_pair(
        champion, challenger, scenarios, GateConfig(), {"max_episode_steps": 150}
    )
    assert decision.promote and decision.paired.only_champion_fails == 20
    assert decision.paired.only_challenger_fails == 0
    assert decision.p_value == pytest.approx(0.5**20)
    registry.set_champion(name, stands)
    record_decision(decision, champion, challenger)
    client = MlflowClient(tracking.tracking_uri())
    assert str(client.get_model_version_by_alias(name, "champion").version) == stands
    assert str(client.get_model_version_by_alias(name, "previous-champion").version) == falls
    assert client.get_model_version(name, stands).tags["gate"] == "promoted"
    back = evaluate_pair(challenger, champion, scenarios, GateConfig(), {"max_episode_steps": 150})
    assert not back.promote and back.p_value == 1.0
    lander = registry.VersionInfo(name, "9", "r", "lunar-lander", 0, None)
    with pytest.raises(registry.RegistryError, match="was trained on lunar-lander"):
        evaluate_pair(lander, challenger, scenarios, GateConfig())


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "MLFLOW_TRACKING_URI": f"sqlite:///{cwd / 'mlflow.db'}", "COLUMNS": "200"}
    return subprocess.run(
        [sys.executable, "-m", "flows.cli", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["retrain", "--alpha", "1.5"], "error: alpha: Input should be less than 1"),
        (["retrain", "--alpha", "0"], "error: alpha: Input should be greater than 0"),
        (["retrain", "--method", "magic"], "error: method: Input should be"),
        (["rollback"], "error: champion: model 'gcurriculum-lunar-lander-gc' has no champion yet"),
        (["promote", "3", "--benchmark", "pong"], "error: benchmark: unknown benchmark 'pong'"),
        (["archive", "export", "--out", "a.json"], "error: benchmark: the lunar-lander failure"),
    ],
)
def test_bad_retrain_input_is_one_line_and_moves_nothing(tmp_path, args, message) -> None:
    result = _cli(*args, cwd=tmp_path)
    assert result.returncode == 2, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith(message), result.stderr
    assert not (tmp_path / "runs").exists() and not (tmp_path / "a.json").exists()
