"""Deployments: the served training deployment carries the validated config; prefect.yaml
deploys train, compare and retrain to a process work pool, and a worker runs them."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from mlflow import MlflowClient

from flows.deployments import training_deployment
from schemas.config import RunConfig
from schemas.presets import build_config
from tests.cli import invoke_cli, prefect_server_env
from tests.fixtures import prepared_store


def test_deployment_parameters_round_trip_and_schedule() -> None:
    config = build_config("lunar-lander", "demo", method="base", seed=4)
    deployment = training_deployment(config, cron="0 3 * * *")
    assert deployment.name == "lunar-lander-base-demo"
    assert RunConfig.model_validate(deployment.parameters["config"]) == config
    assert deployment.schedules[0].schedule.cron == "0 3 * * *"
    schema = deployment._parameter_openapi_schema.model_dump()
    assert set(schema["properties"]) == {"config", "run_dir", "register_model", "cores"}
    assert schema["properties"]["cores"]["default"] is None  # two when the other core is free
    assert set(deployment.tags) == {"lunar-lander", "base", "demo"}


def test_prefect_yaml_deploys_and_a_worker_runs_retrain_one_at_a_time(tmp_path: Path) -> None:
    """``prefect deploy --all`` against the test server (Prefect's command line in this
    process), a process worker, two retrain runs
    started through the API: the second waits while the first runs (concurrency limit 1);
    once seen waiting it is cancelled (that it starts after the first ends is Prefect's
    doing, a smoke retrain of CPU time that would show nothing of ours)."""
    from prefect import get_client
    from prefect.deployments import run_deployment
    from prefect.states import Cancelled
    from prefect.testing.cli import invoke_and_assert

    root = Path(__file__).resolve().parents[2]
    env = {
        **os.environ,
        **prefect_server_env(),
        "MLFLOW_TRACKING_URI": f"sqlite:///{prepared_store(tmp_path / 'mlflow.db', tmp_path)}",
        "PREFECT_WORKER_QUERY_SECONDS": "1",  # the worker polls each second, not each 10
    }
    prefect = [sys.executable, "-m", "prefect"]
    # the champion to re-train: one registered smoke run (bootstrapped by the first retrain)
    train = ["train", "--benchmark", "lunar-lander", "--preset", "smoke", "--epochs", "1"]
    champion = str(tmp_path / "champion")
    trained = invoke_cli(
        *train, "--run-dir", champion, cwd=tmp_path, tracking=tmp_path / "mlflow.db"
    )
    assert trained.returncode == 0, trained.stdout + trained.stderr
    # Prefect's own command line, in this process (a process costs 10-15 s of imports here)
    invoke_and_assert(["work-pool", "create", "gcurriculum-process", "--type", "process"])
    invoke_and_assert(["--no-prompt", "deploy", "--all"], temp_dir=str(root))
    with get_client(sync_client=True) as client:
        names = {d.name: d for d in client.read_deployments()}
        assert set(names) == {"train", "compare", "retrain"}
        retrain = names["retrain"]
        assert retrain.global_concurrency_limit.limit == 1
        assert retrain.schedules[0].schedule.timezone == "Europe/Berlin"
    worker = subprocess.Popen(
        [*prefect, "worker", "start", "--pool", "gcurriculum-process"],
        cwd=root,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        params = {
            "request": {
                "benchmark": "lunar-lander",
                "preset": "smoke",
                "epochs": 1,
                "runs_root": str(tmp_path / "runs"),
                "gate": {"test_size": 40},  # the gate's size is not what this tests
            }
        }
        first = run_deployment("retrain/retrain", parameters=params, timeout=0)
        second = run_deployment("retrain/retrain", parameters=params, timeout=0)
        seen: set[tuple[str, str]] = set()
        waiting = {("Running", "AwaitingConcurrencySlot"), ("AwaitingConcurrencySlot", "Running")}
        with get_client(sync_client=True) as client:
            for _ in range(450):  # up to 15 min: a loaded 2-core machine, a smoke retrain
                a, b = (client.read_flow_run(r.id).state for r in (first, second))
                seen.add((a.name, b.name))
                if (a.name, b.name) in waiting:  # the waiting one goes no further
                    idle = second if b.name == "AwaitingConcurrencySlot" else first
                    client.set_flow_run_state(idle.id, Cancelled(), force=True)
                if a.is_final() and b.is_final():
                    break
                time.sleep(1)
        assert sorted([a.name, b.name]) == ["Cancelled", "Completed"], seen
        assert seen & waiting  # one waited while the other ran
        assert not any(x == y == "Running" for x, y in seen)
    finally:
        os.killpg(worker.pid, signal.SIGTERM)
        try:
            worker.wait(timeout=60)
        except subprocess.TimeoutExpired:  # a loaded machine: the worker's shutdown is slow
            os.killpg(worker.pid, signal.SIGKILL)
            worker.wait(timeout=60)
    client = MlflowClient(f"sqlite:///{tmp_path / 'mlflow.db'}")
    name = "gcurriculum-lunar-lander-gc"
    assert str(client.get_model_version_by_alias(name, "champion").version) == "1"
    assert "bootstrapped" in client.get_model_version(name, "1").tags
    assert client.get_model_version(name, "2").tags["gate"] == "rejected"
    assert len(client.search_model_versions(f"name = '{name}'")) == 2  # the cancelled one made none


def test_retrain_deployment_waits_its_turn_and_keeps_its_time_zone() -> None:
    from flows.deployments import retrain_deployment
    from schemas.promotion import RetrainConfig

    request = RetrainConfig(benchmark="hopper", preset="smoke", epochs=3)
    deployment = retrain_deployment(request, cron="30 2 * * *", timezone="America/New_York")
    assert deployment.name == "retrain-hopper-gc"
    assert RetrainConfig.model_validate(deployment.parameters["request"]) == request
    schedule = deployment.schedules[0].schedule
    assert (schedule.cron, schedule.timezone) == ("30 2 * * *", "America/New_York")
    assert deployment.concurrency_limit == 1
    assert deployment.concurrency_options.collision_strategy == "ENQUEUE"
