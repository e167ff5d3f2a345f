"""A lone run on two processes: the records of the sequential order, seed for seed; workers that
never outlive their run; and how many processes a run takes.

With ``cores=2`` epoch N's evaluation runs in a worker process while the flow's process
searches and trains epoch N + 1, and the final test is split between the two
(`flows.genetic_curriculum`). The reference is the same config on one process.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mlflow import MlflowClient

from flows.genetic_curriculum import genetic_curriculum
from gc_lib.results.run_store import RunStore
from gc_lib.rl.agents import load_agent
from schemas import metrics as M
from schemas.presets import build_config
from schemas.results import RunHandle, RunManifest, without_timings
from tasks.stages import EvaluationPart, evaluation_part_task, evaluation_rows
from tests.agent_state import same_weights
from tests.cli import invoke_cli, start_cli
from tests.fixtures import prepared_store

SET = ["ga.consumption=generation", "ga.curriculum_size=20"]  # the GA breeds
OVERRIDES = {"epochs": 3, "ga.consumption": "generation", "ga.curriculum_size": 20}


def _config():
    return build_config("lunar-lander", "smoke", seed=0, overrides=OVERRIDES)


def _same_records(run: RunManifest, reference: RunManifest) -> None:
    assert [without_timings(r.model_dump()) for r in run.epochs] == [
        without_timings(r.model_dump()) for r in reference.epochs
    ]
    assert without_timings(run.final_test.model_dump()) == without_timings(
        reference.final_test.model_dump()
    )


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The config trained on one process (its own MLflow store)."""
    root = tmp_path_factory.mktemp("sequential")
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("MLFLOW_TRACKING_URI", f"sqlite:///{prepared_store(root / 'mlflow.db', root)}")
        genetic_curriculum(_config(), str(root / "run"), False, cores=1)
    return root / "run"


def test_two_processes_give_the_records_of_one(reference: Path, mlflow_store: Path) -> None:
    run_dir = mlflow_store.parent / "two"
    summary = genetic_curriculum(_config(), str(run_dir), False, cores=2)
    run, ref = RunStore(run_dir).read_manifest(), RunStore(reference).read_manifest()
    _same_records(run, ref)
    # the selected epoch is not the last: its final test was split over both processes
    assert run.final_test.selected_epoch != run.final_test.final_epoch
    assert all(r.ga.iterations >= 2 for r in run.epochs)  # bred populations too
    agent = run.config.agent
    assert same_weights(
        load_agent(agent, RunStore(reference).epoch_dir(3)),
        load_agent(agent, run_dir / "epochs/0003"),
    )
    for record in run.epochs:  # each epoch says how long it took and what its phases took
        assert record.wall_seconds is not None and record.wall_seconds > 0
        assert record.train.cpu_seconds is not None and record.train.cpu_seconds > 0
        assert record.ga.started_at_seconds is not None
        assert record.committed_at_seconds > record.ga.started_at_seconds
    commits = [r.committed_at_seconds for r in run.epochs]
    assert commits == sorted(commits)
    client = MlflowClient(f"sqlite:///{mlflow_store / 'mlflow.db'}")
    for key in (M.FAILURE_RATE, M.WALL_SECONDS, M.EVAL_SECONDS):  # one point per epoch
        steps = [m.step for m in client.get_metric_history(summary.mlflow_run_id, key)]
        assert sorted(steps) == [1, 2, 3], key
    assert client.get_run(summary.mlflow_run_id).info.status == "FINISHED"
    # the failure GIFs, drawn by the main process while the worker evaluated, are the same
    reference_client = MlflowClient(f"sqlite:///{reference.parent / 'mlflow.db'}")
    renders = _renders(client, summary.mlflow_run_id)
    assert renders == _renders(reference_client, RunStore(reference).read_manifest().mlflow_run_id)
    assert [name.split("/")[1] for name in renders] == ["epoch_0001", "epoch_0002", "epoch_0003"]


def test_an_evaluation_played_in_parts_is_the_whole_evaluation(reference: Path) -> None:
    """Cut anywhere (inside a set, on a set's edge, none at all), the parts of an epoch's
    evaluation joined are what one part of it all plays: the results of every set, in order."""
    manifest = RunStore(reference).read_manifest()
    handle = RunHandle(run_dir=str(reference), mlflow_run_id=manifest.mlflow_run_id, next_epoch=4)
    rows = evaluation_rows(handle, 3)
    config = manifest.config
    assert rows == config.test_set_size + config.validation_set_size + 2 * 20  # + curriculum
    whole = evaluation_part_task.fn(handle, 3)
    assert [len(results) for results in whole.results] == [8, 4, 20, 20]
    for cuts in ([0, 5, 13, rows], [0, 12, rows], [0, 31, 31, rows]):
        parts = [evaluation_part_task.fn(handle, 3, a, b) for a, b in itertools.pairwise(cuts)]
        assert EvaluationPart.joined(parts).results == whole.results, cuts
    failed = [i for i, r in enumerate(whole.results[0]) if r.failed]
    assert failed == RunStore(reference).read_test_failures(3)  # what the epoch committed


def _renders(client: MlflowClient, run_id: str) -> list[str]:
    return [
        artifact.path
        for epoch in (1, 2, 3)
        for artifact in client.list_artifacts(run_id, f"renders/epoch_{epoch:04d}")
    ]


def _children(pid: int) -> list[int]:
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        with contextlib.suppress(OSError):
            fields = stat.read_text().rsplit(")", 1)[1].split()
            if int(fields[1]) == pid:
                found.append(int(stat.parent.name))
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_a_killed_run_takes_its_evaluating_worker_with_it(reference: Path, tmp_path: Path) -> None:
    """SIGKILL to the run's process alone (not its group: nothing else is told) while its
    worker evaluates epoch 1: the worker dies too, commits nothing, and a resume ends as the
    run on one process. (``python -m gcurriculum`` runs gcurriculum/__main__.py, which calls
    ``main()`` with no ``if __name__ == "__main__":`` guard: a worker spawned as Python's
    spawn does by default would run it again, training a second run inside the worker.)"""
    command = ["train", "--preset", "smoke", "--seed", "0", "--epochs", "3", "--no-register"]
    command += ["--run-dir", "run", *(arg for item in SET for arg in ("--set", item))]
    prepared_store(tmp_path / "mlflow.db", tmp_path)
    process = start_cli(*command, cwd=tmp_path, env={"GCURRICULUM_CORES": "2"})
    assert process.stderr is not None
    lines = []
    for line in process.stderr:
        lines.append(line)
        if "epoch 2/3 · GA iteration 1/" in line:  # epoch 1 went to the worker just before
            workers = _children(process.pid)
            os.kill(process.pid, signal.SIGKILL)
            break
    process.wait(timeout=60)
    assert process.returncode == -signal.SIGKILL, "".join(lines[-20:])
    assert workers  # the evaluating worker (and multiprocessing's resource tracker)
    deadline = time.monotonic() + 10
    while any(map(_alive, workers)) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(map(_alive, workers))
    evaluated = any("epoch 1/3 · test failure rate" in line for line in lines)
    time.sleep(2)  # a surviving worker would commit epoch 1 by now
    assert RunStore(tmp_path / "run").read_manifest().last_epoch == (1 if evaluated else 0)

    resumed = invoke_cli("resume", "run", "--no-register", cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    _same_records(RunStore(tmp_path / "run").read_manifest(), RunStore(reference).read_manifest())


def _processes_in(lock_dir: Path, held: list[int], env: dict[str, str]) -> str:
    """What `run_processes` answers in a fresh process whose CPU claims live in ``lock_dir``
    (its temporary directory), with the CPUs ``held`` claimed by this process."""
    directory = lock_dir / f"gcurriculum-cpus-{os.getuid()}"
    directory.mkdir(mode=0o700, exist_ok=True)
    import fcntl

    handles = []
    for cpu in held:
        handle = (directory / f"{cpu}.lock").open("ab")
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        handles.append(handle)
    code = "from gc_lib.system.threads import run_processes as r; print(r())"
    try:
        done = subprocess.run(
            [sys.executable, "-c", code],
            env={**os.environ, "TMPDIR": str(lock_dir), **env},
            capture_output=True,
            text=True,
            timeout=120,
        )
    finally:
        for handle in handles:
            handle.close()
    return (done.stdout + done.stderr).strip().splitlines()[-1]


def test_a_run_takes_a_second_core_only_when_it_is_free(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from gc_lib.system.threads import machine_cpus, run_processes

    cpus = machine_cpus()
    if len(cpus) < 2:
        pytest.skip("one CPU")
    auto = {"GCURRICULUM_CORES": ""}
    assert _processes_in(tmp_path, [], auto) == "2"  # alone on the machine
    assert _processes_in(tmp_path, cpus[1:], auto) == "1"  # every other CPU is claimed
    assert run_processes(3) == 3  # as asked, claimed or not
    monkeypatch.setenv("GCURRICULUM_CORES", "3")
    assert run_processes() == 3
    monkeypatch.setenv("GCURRICULUM_CORES", "")
    monkeypatch.setenv("GCURRICULUM_PIN_CPU", "0")  # no claims: nothing says the run is alone
    assert run_processes() == 1
    monkeypatch.setenv("GCURRICULUM_CORES", "0")
    with pytest.raises(
        ValueError, match=r"^GCURRICULUM_CORES: a whole number of processes \(1 or more\), got '0'$"
    ):
        run_processes()
    with pytest.raises(ValueError, match="cores: at least 1 process, got 0"):
        run_processes(0)


def test_a_bad_core_count_is_refused_before_anything_is_written(tmp_path: Path) -> None:
    refused = invoke_cli(
        "train", "--preset", "smoke", "--cores", "0", "--run-dir", "r", cwd=tmp_path
    )
    assert refused.returncode == 2
    assert "--cores" in refused.stderr and not (tmp_path / "r").exists()
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("GCURRICULUM_CORES", "two")
        refused = invoke_cli("train", "--preset", "smoke", "--run-dir", "r", cwd=tmp_path)
    assert refused.returncode == 2
    assert refused.stderr.strip().splitlines()[-1] == (
        "error: GCURRICULUM_CORES: a whole number of processes (1 or more), got 'two'"
    )
    assert not (tmp_path / "r").exists()
