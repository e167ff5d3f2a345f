"""SIGKILL at any moment, then resume: the run ends exactly as an uninterrupted one.

A real training process (``gcurriculum train``) is killed with SIGKILL — its whole process
group, as a container kill would — in the GA, in training, between training and the commit, at
a random moment of evaluation and just after a commit (each moment on one of the two backends),
then resumed each time, on the session's Prefect server. The same config trained straight
through, in the test's process, is the reference (a run's own ephemeral Prefect server, as on a
fresh machine, is tests/flows/test_own_environment.py's). Per-epoch records, the final policy
and MLflow's metric history must agree, with exactly one point per metric per epoch.
"""

from __future__ import annotations

import contextlib
import os
import random
import signal
import subprocess
import threading
from pathlib import Path

import pytest
from mlflow import MlflowClient

from gc_lib.results.run_store import RunStore
from gc_lib.rl.agents import load_agent
from schemas import metrics as M
from schemas.results import without_timings
from tests.agent_state import BACKENDS, same_weights
from tests.cli import invoke_cli, start_cli

ARGS = ["--preset", "smoke", "--seed", "5", "--epochs", "2", "--no-register"]
ARGS += ["--set", "ga.consumption=generation", "--set", "ga.curriculum_size=20"]  # GA breeds


def _killpg(pid: int) -> None:
    with contextlib.suppress(ProcessLookupError):
        os.killpg(pid, signal.SIGKILL)


def _kill_when(
    process: subprocess.Popen[str], pattern: str, delay: float = 0.0, at_latest: str = ""
) -> bool:
    """SIGKILL the process group ``delay`` s after a log line contains ``pattern``, or at once
    when a line containing ``at_latest`` comes first (a fast machine must not run past the
    stretch the kill is meant for); False if the process ended on its own."""
    assert process.stderr is not None
    timer: threading.Timer | None = None
    for line in process.stderr:
        if timer is None and pattern in line:
            timer = threading.Timer(delay, _killpg, (process.pid,))
            timer.start()
            if not delay:
                timer.join()
        elif timer is not None and at_latest and at_latest in line:
            timer.cancel()
            _killpg(process.pid)
    process.wait(timeout=60)
    return timer is not None and process.returncode == -signal.SIGKILL


@pytest.mark.parametrize("backend", BACKENDS)
def test_sigkill_anywhere_then_resume_equals_an_uninterrupted_run(
    tmp_path: Path, backend: str
) -> None:
    args = [*ARGS, "--set", f"agent.backend={backend}"]
    # the interrupted run in processes on the session's server, the straight one in this one
    straight = ["train", *args, "--run-dir", "reference"]
    trained = invoke_cli(*straight, cwd=tmp_path, tracking=tmp_path / "mlflow.db")
    assert trained.returncode == 0, trained.stderr
    rng = random.Random(0)
    # a random moment of epoch 1's evaluation, as long as it took in the reference run
    evaluation = RunStore(tmp_path / "reference").read_manifest().epochs[0].eval_seconds
    kills = [
        ("epoch 1/2 · GA iteration 1/", 0.0),  # in the GA
        ("epoch 1/2 · training 150/300", 0.0),  # in training
        ("epoch 2/2 · training 300/300", 0.0),  # trained, evaluation and commit to come
        ("epoch 1/2 · training 300/300", rng.uniform(0.1, 0.9) * evaluation),  # in evaluation
        ("epoch 2/2 · test failure rate", 0.0),  # just after the last commit and its logging
    ]
    # each moment once over the two backends (every kill and resume replays the pipeline's
    # own state, the backend only its checkpoint's): sbx the GA, the commit and after it,
    # sb3 training and evaluation
    kills = kills[0::2] if backend == "sbx" else kills[1::2]
    command = ["train", *args, "--run-dir", "run"]
    killed = 0
    for pattern, delay in kills:
        stretch_end = "epoch 1/2 · test failure rate" if delay else ""
        killed += _kill_when(start_cli(*command, cwd=tmp_path), pattern, delay, stretch_end)
        command = ["resume", "run", "--no-register"]
    assert killed == len(kills)
    assert start_cli(*command, cwd=tmp_path).wait(timeout=600) == 0

    ref, run = RunStore(tmp_path / "reference"), RunStore(tmp_path / "run")
    ref_manifest, run_manifest = ref.read_manifest(), run.read_manifest()
    assert all(r.ga.iterations >= 2 for r in ref_manifest.epochs)  # bred populations too
    ref_epochs = [without_timings(r.model_dump()) for r in ref_manifest.epochs]
    assert [without_timings(r.model_dump()) for r in run_manifest.epochs] == ref_epochs
    assert run_manifest.final_test == ref_manifest.final_test
    agent = run_manifest.config.agent
    assert agent.backend == backend
    assert same_weights(load_agent(agent, ref.epoch_dir(2)), load_agent(agent, run.epoch_dir(2)))

    client = MlflowClient(f"sqlite:///{tmp_path / 'mlflow.db'}")
    mlflow_run = client.get_run(run_manifest.mlflow_run_id)
    assert mlflow_run.info.status == "FINISHED"
    epoch_keys = ref_manifest.epochs[0].metrics().keys()
    for key in epoch_keys:
        steps = [m.step for m in client.get_metric_history(mlflow_run.info.run_id, key)]
        assert sorted(steps) == [1, 2], key
    for key in (M.FAILURE_RATE, M.REWARD, M.COVERAGE, M.BRED_SHARE):
        history = client.get_metric_history(mlflow_run.info.run_id, key)
        ref_history = client.get_metric_history(ref_manifest.mlflow_run_id, key)
        assert sorted((m.step, m.value) for m in history) == sorted(
            (m.step, m.value) for m in ref_history
        )
