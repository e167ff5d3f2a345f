"""End to end: the smoke preset through the real Prefect flow into a real MLflow store."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import mlflow
import numpy as np
import pytest
from mlflow import MlflowClient

from flows.genetic_curriculum import genetic_curriculum
from gc_lib.benchmarks import make_env
from gc_lib.benchmarks.options import env_kwargs
from gc_lib.genome.seeding import VALIDATION_SEED_BASE, stream
from gc_lib.results.run_store import RunStore
from gc_lib.rl.agents import load_agent
from gc_lib.rl.evaluation import play
from gc_lib.rl.policies import SB3Policy
from gc_lib.system.code_version import code_version
from gc_lib.system.host import host_description
from schemas import Curriculum
from schemas import metrics as M
from schemas.presets import build_config
from tasks.stages import ResumeMismatch
from tasks.tracking import tracking_uri

EPOCH_METRICS = (
    M.FAILURE_RATE,
    M.FAILURE_RATE_STDERR,
    M.REWARD,
    M.REWARD_STDERR,
    M.CURRICULUM_SIZE,
    M.BRED_SHARE,
    M.ITERATIONS,
    M.SEARCH_EPISODES,
    M.GENOME_LENGTH,
    M.REALISED_LENGTH,
    M.FALLBACK_SHARE,
    M.TRAIN_DISTANCE,
    M.COVERAGE,
    M.CURRICULUM_FAILED_AGAIN,
    M.VALIDATION_FAILURE_RATE,
    M.VALIDATION_REWARD,
    M.ENV_STEPS_TOTAL,
    M.SEARCH_SECONDS,
    M.TRAIN_SECONDS,
    M.EVAL_SECONDS,
)


def _history(client: MlflowClient, run_id: str, key: str) -> list[tuple[int, float]]:
    return sorted((m.step, m.value) for m in client.get_metric_history(run_id, key))


def test_smoke_run_lands_metrics_curricula_and_a_loadable_model(mlflow_store: Path) -> None:
    config = build_config(
        "lunar-lander", "smoke", method="gc", seed=3, overrides={"ga.consumption": "sized"}
    )
    summary = genetic_curriculum(config, str(mlflow_store / "run"))
    client = MlflowClient(tracking_uri())

    experiment = client.get_experiment_by_name("gcurriculum-lunar-lander")
    assert experiment is not None and summary.experiment_name == experiment.name
    # MLflow's UI opens a model-training experiment on its runs, not on GenAI traces
    assert experiment.tags["mlflow.experimentKind"] == "custom_model_development"
    run = client.get_run(summary.mlflow_run_id)
    assert run.info.status == "FINISHED" and run.info.experiment_id == experiment.experiment_id
    assert run.data.params.items() >= config.flat_params().items()
    assert run.data.tags["method"] == "gc" and run.data.tags["seed"] == "3"

    manifest = RunStore(summary.run_dir).read_manifest()
    assert [r.epoch for r in manifest.epochs] == [1, 2]
    for key in EPOCH_METRICS:
        history = _history(client, run.info.run_id, key)
        assert [step for step, _ in history] == [1, 2], key
    store = RunStore(summary.run_dir)
    for record in manifest.epochs:
        logged = dict(_history(client, run.info.run_id, M.FAILURE_RATE))
        assert logged[record.epoch] == record.evaluation.failure_rate
        bred = dict(_history(client, run.info.run_id, M.BRED_SHARE))
        assert bred[record.epoch] == record.ga.bred_share
        coverage = dict(_history(client, run.info.run_id, M.COVERAGE))
        assert coverage[record.epoch] == record.train.curriculum_coverage > 0
        curriculum = store.read_curriculum(record.epoch)
        # sized: the curriculum is as long as the epoch's expected episodes, at most M_train
        assert record.ga.curriculum_size == len(curriculum.genomes) == len(curriculum.realised)
        assert record.ga.curriculum_size == record.ga.extra["curriculum_target"]
        assert 1 <= record.ga.curriculum_size <= config.ga.curriculum_size
        assert record.validation is not None and record.validation.episodes == 4
        # the curriculum replayed by the frozen policy and the trained one, as `play` gives
        retest = store.read_curriculum_retest(record.epoch)
        assert retest is not None and retest.scenarios == len(curriculum.genomes)
        shuffled = stream(config.seed, "order", record.epoch).permutation(retest.scenarios)
        assert retest.order == shuffled.tolist()  # sized consumption plays them shuffled
        assert retest.played == round(record.train.curriculum_coverage * retest.scenarios)
        replays = play(
            config.benchmark,
            [
                (SB3Policy(load_agent(config.agent, store.epoch_dir(e))), curriculum.scenarios)
                for e in (record.epoch - 1, record.epoch)
            ],
            env_kwargs(config),
            config.rollout_envs,
        )
        assert [retest.failed_before, retest.failed_after] == [
            [i for i, r in enumerate(rs) if r.failed] for rs in replays
        ]
        again = dict(_history(client, run.info.run_id, M.CURRICULUM_FAILED_AGAIN))
        assert again[record.epoch] == record.curriculum_failed_again == retest.failed_again
    validation = store.read_validation_set()
    test_set = store.read_test_set()
    assert [g.seed for g in validation] == [VALIDATION_SEED_BASE + i for i in range(4)]
    assert not {g.seed for g in validation} & {g.seed for g in test_set}
    steps = [v for _, v in _history(client, run.info.run_id, M.ENV_STEPS_TOTAL)]
    assert steps[1] > steps[0] > config.steps_per_epoch

    artifacts = {a.path for a in client.list_artifacts(run.info.run_id, "curricula")}
    assert artifacts == {"curricula/epoch_0001.json", "curricula/epoch_0002.json"}
    local = client.download_artifacts(
        run.info.run_id, "curricula/epoch_0002.json", str(mlflow_store)
    )
    logged_curriculum = Curriculum.load(local)
    assert logged_curriculum == RunStore(summary.run_dir).read_curriculum(2)
    assert all(len(g.genes) == 17 for g in logged_curriculum.realised)
    renders = [a.path for a in client.list_artifacts(run.info.run_id, "renders/epoch_0002")]
    assert len(renders) == 1 and renders[0].endswith(".gif")  # one failing test scenario
    results = {a.path for a in client.list_artifacts(run.info.run_id, "results")}
    assert results == {"results/epochs.md", "results/epochs.csv", "results/training_curve.png"}

    final_test = manifest.final_test
    assert final_test is not None and final_test.scenarios == config.final_test_set_size == 8
    note = client.get_run(run.info.run_id).data.tags["mlflow.note.content"]
    assert note.startswith("**gc** on lunar-lander, seed 3") and "| test failure rate |" in note
    assert f"{100 * final_test.selected.failure_rate:.2f} %" in note
    assert final_test.selected_epoch == manifest.selected_epoch
    metrics = run.data.metrics
    assert metrics[M.FINAL_FAILURE_RATE] == final_test.final.failure_rate
    assert metrics[M.SELECTED_FAILURE_RATE] == final_test.selected.failure_rate
    assert metrics[M.SELECTED_EPOCH] == final_test.selected_epoch

    assert summary.model_uri == "models:/gcurriculum-lunar-lander-gc/1"
    mlflow.set_tracking_uri(tracking_uri())
    model = mlflow.pyfunc.load_model(summary.model_uri)
    obs = np.random.default_rng(0).uniform(-1, 1, size=(5, 8)).astype(np.float32)
    actions = model.predict(obs)
    assert actions.shape == (5, 2) and np.all(np.abs(actions) <= 1)
    # the registered policy is the validation-selected epoch's
    agent = load_agent(config.agent, store.epoch_dir(final_test.selected_epoch))
    assert np.allclose(actions, agent.predict(obs, deterministic=True)[0], atol=1e-6)
    version = client.get_model_version("gcurriculum-lunar-lander-gc", "1")
    assert version.run_id == run.info.run_id
    assert version.tags["epoch"] == str(final_test.selected_epoch)


OUTSIDE_CLIENT = """
import sys, gymnasium as gym, mlflow, numpy as np
model = mlflow.pyfunc.load_model(sys.argv[1])
env = gym.make("LunarLanderContinuous-v3", max_episode_steps=50)
obs, _ = env.reset(seed=0)
for _ in range(50):
    obs, reward, terminated, truncated, _ = env.step(model.predict(obs[None].astype(np.float32))[0])
    if terminated or truncated:
        break
ours = sorted({m.split(".")[0] for m in sys.modules} & {"gc_lib", "schemas", "tasks", "flows"})
print(model.metadata.flavors["python_function"]["config"]["backend"], ours)
"""


@pytest.mark.parametrize("backend", ["sb3", "sbx"])
def test_an_outside_client_plays_the_registered_model(mlflow_store: Path, backend: str) -> None:
    """The registered pyfunc model loads and plays an episode with MLflow, gymnasium and the
    backend only: none of this project's packages is imported."""
    overrides = {"epochs": 1, "agent.backend": backend}
    config = build_config("lunar-lander", "smoke", method="base", overrides=overrides)
    summary = genetic_curriculum(config, str(mlflow_store / "run"))
    mlflow.set_tracking_uri(tracking_uri())
    played = subprocess.run(
        [sys.executable, "-I", "-c", OUTSIDE_CLIENT, summary.model_uri],
        capture_output=True,
        text=True,
        check=False,
        cwd=mlflow_store,
        env={**os.environ, "MLFLOW_TRACKING_URI": tracking_uri()},
    )
    assert played.returncode == 0, played.stderr[-2000:]
    assert played.stdout.split() == [backend, "[]"]
    version = MlflowClient(tracking_uri()).get_model_version(
        "gcurriculum-lunar-lander-base", summary.model_uri.rsplit("/", 1)[1]
    )
    run = MlflowClient(tracking_uri()).get_run(version.run_id)
    assert run.data.params["agent.backend"] == backend


def test_resume_continues_the_same_mlflow_run_without_redoing_epochs(mlflow_store: Path) -> None:
    run_dir = str(mlflow_store / "run")
    one = build_config("lunar-lander", "smoke", method="base", overrides={"epochs": 1})
    first = genetic_curriculum(one, run_dir, register_model=False)
    store = RunStore(run_dir)
    manifest = store.read_manifest()
    epoch_one = manifest.epochs[0]
    assert epoch_one.ga.iterations == 0  # base trains on random scenarios, no GA
    client = MlflowClient(tracking_uri())
    assert manifest.code_versions == [code_version()]
    assert manifest.hosts == [host_description()]
    assert client.get_run(first.mlflow_run_id).data.tags["code_version"] == code_version()
    assert client.get_run(first.mlflow_run_id).data.tags["host"] == host_description()
    # as if made before manifests named their code, and computed on another machine: the
    # resume says so, then adds its own
    manifest.code_versions = []
    manifest.hosts = ["Other CPU, x86_64, avx2; numpy 1.0"]
    store.write_manifest(manifest)

    # leftovers of an interrupted epoch 2 (a half-written curriculum) are redone, not trusted
    store.epoch_dir(2).mkdir(parents=True)
    store.curriculum_path(2).write_text("{ truncated")

    two = one.model_copy(update={"epochs": 2})
    second = genetic_curriculum(two, run_dir, register_model=False)
    assert second.mlflow_run_id == first.mlflow_run_id
    assert second.epochs[0] == epoch_one
    assert store.read_manifest().code_versions == ["unrecorded", code_version()]
    assert store.read_manifest().hosts == ["Other CPU, x86_64, avx2; numpy 1.0", host_description()]
    tags = client.get_run(first.mlflow_run_id).data.tags
    assert tags["code_version"] == f"unrecorded, {code_version()}"
    assert tags["host"] == f"Other CPU, x86_64, avx2; numpy 1.0; {host_description()}"
    assert [s for s, _ in _history(client, first.mlflow_run_id, M.FAILURE_RATE)] == [1, 2]
    assert client.get_run(first.mlflow_run_id).info.status == "FINISHED"
    json.loads(store.curriculum_path(2).read_text())  # rewritten whole

    other = two.model_copy(update={"seed": 9})
    with pytest.raises(ResumeMismatch, match="different configuration"):
        genetic_curriculum(other, run_dir, register_model=False)


@pytest.mark.parametrize(
    "benchmark", ["bipedal-walker-hardcore", "bipedal-walker-system", "hopper", "walker"]
)
def test_every_benchmark_trains_through_the_same_flow(mlflow_store: Path, benchmark: str) -> None:
    config = build_config(benchmark, "smoke", method="gc", seed=1, overrides={"epochs": 1})
    summary = genetic_curriculum(config, str(mlflow_store / benchmark))
    client = MlflowClient(tracking_uri())
    run = client.get_run(summary.mlflow_run_id)
    assert run.info.status == "FINISHED"
    assert client.get_experiment(run.info.experiment_id).name == f"gcurriculum-{benchmark}"
    assert [s for s, _ in _history(client, run.info.run_id, M.FAILURE_RATE)] == [1]
    store = RunStore(summary.run_dir)
    first = store.read_curriculum(1)  # the untrained agent fails within the smoke budget
    assert first.benchmark == benchmark and first.genomes
    for record in store.read_manifest().epochs:
        assert record.ga.curriculum_size == len(store.read_curriculum(record.epoch).genomes)
    assert summary.model_uri == f"models:/gcurriculum-{benchmark}-gc/1"
    renders = client.list_artifacts(run.info.run_id, "renders/epoch_0001")
    assert len(renders) == min(1, store.read_manifest().epochs[0].evaluation.failures)
    mlflow.set_tracking_uri(tracking_uri())
    model = mlflow.pyfunc.load_model(summary.model_uri)
    env = make_env(benchmark)
    obs = np.zeros((3, *env.observation_space.shape), dtype=np.float32)
    assert model.predict(obs).shape == (3, *env.action_space.shape)
