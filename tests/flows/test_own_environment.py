"""Stock gymnasium environments outside the paper through the same flow: experiment per
environment id, realised curricula, metrics and a registered model; and the Python route for
an environment class a user wrote."""

from __future__ import annotations

import json
import os
import shutil
import sqlite3
import subprocess
import sys
from contextlib import closing
from pathlib import Path

import pytest
from mlflow import MlflowClient

import tests.envs.gusty
from flows.compare import compare_methods
from flows.genetic_curriculum import genetic_curriculum
from gc_lib.benchmarks.options import env_kwargs_of_record
from gc_lib.results.run_store import RunStore
from schemas import metrics as M
from schemas.config import CompareConfig, FailureSpec
from schemas.presets import build_config
from tasks import registry
from tasks.tracking import load_registered_policy, tracking_uri
from tests.cli import invoke_cli
from tests.fixtures import prepared_store

ENVIRONMENTS = {
    "Pendulum-v1": ({"kind": "return_below", "threshold": -400.0}, 2),
    "MountainCarContinuous-v0": ({"kind": "terminated", "timeout": "failure"}, 1),
    "InvertedPendulum-v5": ({"kind": "terminated"}, 4),
}


@pytest.mark.parametrize("env_id", sorted(ENVIRONMENTS))
def test_a_stock_environment_trains_through_the_flow(mlflow_store: Path, env_id: str) -> None:
    failure, draws = ENVIRONMENTS[env_id]
    config = build_config(
        env_id, "smoke", method="gc", overrides={"epochs": 1, "env.failure": failure}
    )
    summary = genetic_curriculum(config, str(mlflow_store / "run"))
    client = MlflowClient(tracking_uri())
    experiment = client.get_experiment_by_name(f"gcurriculum-{env_id}")
    assert experiment is not None and summary.experiment_name == experiment.name
    run = client.get_run(summary.mlflow_run_id)
    assert run.info.status == "FINISHED"
    assert [m.step for m in client.get_metric_history(run.info.run_id, M.FAILURE_RATE)] == [1]
    store = RunStore(summary.run_dir)
    curriculum = store.read_curriculum(1)
    record = store.read_manifest().epochs[0]
    assert len(curriculum.realised) == record.ga.curriculum_size
    assert all(len(g.genes) == draws for g in curriculum.realised)
    assert record.evaluation.episodes == config.test_set_size
    assert summary.model_uri == f"models:/gcurriculum-{env_id}-gc/1"
    # whoever loads the model (evaluate --model-uri, the promotion gate) plays the same episodes
    _, model_config = load_registered_policy(summary.model_uri)
    expected = {"failure": config.env.failure, "scenario_steps": (), "max_episode_steps": 100}
    assert model_config["benchmark"] == env_id
    assert env_kwargs_of_record(model_config["environment"]) == expected
    assert registry.version_info(f"gcurriculum-{env_id}-gc", "1").env_options == expected


def test_an_environment_without_a_failure_predicate_trains_and_registers(
    mlflow_store: Path,
) -> None:
    """No ``--failure``: the documented default (an episode fails when the environment
    terminates it; Pendulum never does) all the way to the registered model."""
    config = build_config("Pendulum-v1", "smoke", method="gc", overrides={"epochs": 1})
    assert config.env.failure is None
    summary = genetic_curriculum(config, str(mlflow_store / "run"))
    assert summary.model_uri == "models:/gcurriculum-Pendulum-v1-gc/1"
    record = RunStore(summary.run_dir).read_manifest().epochs[0]
    assert record.evaluation.failures == 0 and record.evaluation.outcomes == {"timeout": 8}
    _, model_config = load_registered_policy(summary.model_uri)
    expected = {"failure": None, "scenario_steps": (), "max_episode_steps": 100}
    assert env_kwargs_of_record(model_config["environment"]) == expected


def test_an_environment_class_of_ones_own_from_python(mlflow_store: Path) -> None:
    """A user's module registers its environment; the id names the module, so any process
    (Dask workers, a Prefect worker) can make it. The gust at step 3 is scenario too."""
    config = build_config(
        "tests.envs.gusty:Gusty-v0",
        "smoke",
        method="gc",
        overrides={
            "epochs": 1,
            "env.scenario_steps": [3],
            "env.failure": {"kind": "info_key", "key": "out_of_range", "timeout": "success"},
        },
    )
    summary = genetic_curriculum(config, str(mlflow_store / "gusty"), register_model=False)
    assert summary.experiment_name == "gcurriculum-tests.envs.gusty-Gusty-v0"
    store = RunStore(summary.run_dir)
    assert {len(g.genes) for g in store.read_curriculum(1).realised} <= {1, 3}
    assert store.read_manifest().epochs[0].evaluation.episodes == 8


def test_the_command_line_finds_an_environment_module_in_the_working_directory(
    tmp_path: Path,
) -> None:
    """``gcurriculum train --env-id my_envs.windy:Gusty-v0`` from the directory holding
    ``my_envs/`` (the installed script, whose sys.path does not hold the working directory), as
    on a fresh machine: no Prefect server but the ephemeral one the run starts itself, in a
    Prefect home of its own."""
    package = tmp_path / "my_envs"
    package.mkdir()
    (package / "__init__.py").write_text("")
    shutil.copy(Path(tests.envs.gusty.__file__), package / "windy.py")
    script = Path(sys.executable).parent / "gcurriculum"
    store = prepared_store(tmp_path / "mlflow.db", tmp_path)
    tracking = {"MLFLOW_TRACKING_URI": f"sqlite:///{store}"}
    env = {**os.environ, **tracking, "PREFECT_HOME": str(tmp_path / "prefect-home")}
    for key in ("PYTHONPATH", "PREFECT_API_URL"):
        env.pop(key, None)

    def cli(*args: str) -> subprocess.CompletedProcess[str]:
        result = subprocess.run(
            [str(script), *args], cwd=tmp_path, env=env, capture_output=True, text=True,
            timeout=300,
        )  # fmt: skip
        assert result.returncode == 0, result.stderr[-2000:]
        return result

    train = ["train", "--env-id", "my_envs.windy:Gusty-v0", "--preset", "smoke", "--epochs", "1"]
    cli(
        *train,
        "--failure",
        "info=out_of_range",
        "--set",
        "env.scenario_steps=[3]",
        "--run-dir",
        "run",
    )
    # the run's flow is in the database of the server it started itself
    with closing(sqlite3.connect(tmp_path / "prefect-home" / "prefect.db")) as db:
        flows = [name for (name,) in db.execute("SELECT name FROM flow")]
    assert flows == ["genetic-curriculum"], flows
    manifest = RunStore(tmp_path / "run").read_manifest()
    assert manifest.config.benchmark == "my_envs.windy:Gusty-v0"
    assert manifest.config.env.failure.key == "out_of_range" and len(manifest.epochs) == 1
    # the registered model knows its environment, failure predicate and step budget
    model = "models:/gcurriculum-my_envs.windy-Gusty-v0-gc/1"
    result = json.loads(cli("evaluate", "--model-uri", model, "--episodes", "8", "--json").stdout)
    # the checkpoint and a replay in this process (a process costs 10-15 s of imports): the
    # module is found from the working directory there too
    checkpoint = invoke_cli(
        "evaluate", "--checkpoint", "run", "--episodes", "8", "--json", cwd=tmp_path, env=tracking
    )
    assert checkpoint.returncode == 0, checkpoint.stderr[-2000:]
    assert result == json.loads(checkpoint.stdout) and result["episodes"] == 8
    assert set(result["outcomes"]) <= {"out_of_range", "timeout"}
    replayed = invoke_cli(
        "replay", "run/epochs/0001/curriculum.json", "--index", "0", "--model-uri", model,
        cwd=tmp_path, env=tracking,
    )  # fmt: skip
    assert replayed.returncode == 0, replayed.stderr[-2000:]


def test_every_genome_method_runs_on_a_stock_environment(mlflow_store: Path) -> None:
    """gc's ablations, single-run and base need nothing of Pendulum but its np_random draws."""
    methods = ["base", "gc-no-mutation", "gc-no-crossover", "random-failure", "single-run"]
    spec = CompareConfig(
        benchmark="Pendulum-v1",
        methods=methods,
        preset="smoke",
        overrides={"epochs": 1, "env.failure": {"kind": "return_below", "threshold": -400.0}},
    )
    summary = compare_methods(spec, str(mlflow_store / "cmp"), workers=1)
    assert summary.failed == [] and [r.label for r in summary.rows] == methods
    for run in summary.runs:
        manifest = RunStore(run.run_dir).read_manifest()
        assert manifest.config.env.failure == FailureSpec(kind="return_below", threshold=-400.0)
        assert manifest.epochs[0].evaluation.episodes == 8
