"""Recovering a run: a damaged committed epoch is named in one line with the way out, and
``resume --from-epoch`` rolls back to an earlier committed epoch; a run resumes from any
working directory into its own MLflow store."""

from __future__ import annotations

from pathlib import Path

import pytest
from mlflow import MlflowClient

from flows.genetic_curriculum import genetic_curriculum
from gc_lib.results.policy_source import load_checkpoint
from gc_lib.results.run_store import KEPT_BUFFERS, RollbackError, RunStore
from gc_lib.rl.evaluation import evaluate
from gc_lib.rl.scenarios import held_out_scenarios
from schemas import metrics as M
from schemas.presets import build_config
from tests.cli import Invocation, invoke_cli


def _errors(result: Invocation) -> list[str]:
    return [line for line in result.stderr.splitlines() if line.startswith("error: ")]


@pytest.fixture
def three_epochs(mlflow_store: Path) -> RunStore:
    config = build_config("lunar-lander", "smoke", method="base", overrides={"epochs": 3})
    genetic_curriculum(config, str(mlflow_store / "run"), register_model=False)
    return RunStore(mlflow_store / "run")


def test_a_damaged_epoch_is_named_and_rolled_back(three_epochs: RunStore, mlflow_store) -> None:
    db = mlflow_store / "mlflow.db"
    old_run = three_epochs.read_manifest().mlflow_run_id
    buffer = three_epochs.epoch_dir(3) / "policy.buffer.pkl"
    buffer.write_bytes(buffer.read_bytes()[:1000])  # a disk that lost the end of the file
    damaged = invoke_cli("resume", "run", "--epochs", "4", cwd=mlflow_store, tracking=db)
    assert damaged.returncode == 2
    assert _errors(damaged) == [
        f"error: {buffer.relative_to(mlflow_store)}: committed epoch 3 cannot be read "
        "(UnpicklingError: pickle data was truncated); roll back with `gcurriculum resume "
        "run --from-epoch 2`"
    ]
    pruned = invoke_cli("resume", "run", "--from-epoch", "1", cwd=mlflow_store, tracking=db)
    assert pruned.returncode == 2 and "can roll back to epoch 2, 3" in _errors(pruned)[0]

    rolled = invoke_cli(
        "resume", "run", "--from-epoch", "2", "--no-register", cwd=mlflow_store, tracking=db
    )
    assert rolled.returncode == 0, rolled.stderr
    manifest = three_epochs.read_manifest()
    assert [r.epoch for r in manifest.epochs] == [1, 2, 3]
    client = MlflowClient(f"sqlite:///{db}")
    new_run = client.get_run(manifest.mlflow_run_id)
    assert manifest.mlflow_run_id != old_run and new_run.info.status == "FINISHED"
    history = client.get_metric_history(new_run.info.run_id, M.FAILURE_RATE)
    assert sorted(m.step for m in history) == [1, 2, 3]  # 1-2 copied, 3 trained again
    assert client.get_run(old_run).data.tags["rolled_back_to"].startswith(new_run.info.run_id)
    assert new_run.data.tags["rolled_back_from"] == f"{old_run} (epoch 2)"


def test_resume_from_another_directory_logs_to_the_runs_own_store(mlflow_store: Path) -> None:
    config = build_config("lunar-lander", "smoke", method="base", overrides={"epochs": 1})
    genetic_curriculum(config, str(mlflow_store / "run"), register_model=False)
    elsewhere = mlflow_store / "elsewhere"
    elsewhere.mkdir()
    result = invoke_cli(
        "resume", str(mlflow_store / "run"), "--epochs", "2", "--no-register", cwd=elsewhere
    )
    assert result.returncode == 0, result.stderr
    assert not (elsewhere / "mlflow.db").exists()
    manifest = RunStore(mlflow_store / "run").read_manifest()
    client = MlflowClient(f"sqlite:///{mlflow_store / 'mlflow.db'}")
    history = client.get_metric_history(manifest.mlflow_run_id, M.FAILURE_RATE)
    assert sorted(m.step for m in history) == [1, 2]


def test_resume_refuses_a_run_whose_test_set_is_missing_before_training(
    mlflow_store: Path,
) -> None:
    config = build_config("lunar-lander", "smoke", method="base", overrides={"epochs": 1})
    genetic_curriculum(config, str(mlflow_store / "run"), register_model=False)
    store = RunStore(mlflow_store / "run")
    store.test_set_path.unlink()
    result = invoke_cli("resume", "run", "--epochs", "2", cwd=mlflow_store)
    assert result.returncode == 2
    assert _errors(result) == [
        "error: run_dir: run/test_set.json is missing: the run's held-out scenarios cannot be "
        "replaced without changing its results; restore it from a copy of the run"
    ]
    assert not store.epoch_dir(2).exists()  # no epoch was trained
    assert [r.epoch for r in store.read_manifest().epochs] == [1]


def test_buffers_are_pruned_and_an_extended_run_makes_its_final_test_again(
    three_epochs: RunStore,
) -> None:
    """The replay buffers of the newest two epochs are kept (a rollback reaches those epochs
    alone). A final test scores the last epoch's policy: a run resumed to more epochs must not
    keep the old one (its selected epoch may stay, so a cache on it alone returned epoch 3's)."""
    assert KEPT_BUFFERS == 2
    assert [three_epochs.has_buffers(e) for e in range(4)] == [False, False, True, True]
    assert three_epochs.reachable_epochs() == [2, 3]
    with pytest.raises(RollbackError, match=r"epoch 1's replay buffer was pruned; .* epoch 2, 3"):
        three_epochs.rollback(1)
    with pytest.raises(RollbackError, match="epoch 7 is not committed"):
        three_epochs.rollback(7)

    before = three_epochs.read_manifest()
    assert before.final_test is not None and before.final_test.final_epoch == 3
    config = before.config.model_copy(update={"epochs": 4})
    genetic_curriculum(config, str(three_epochs.root), register_model=False)
    after = three_epochs.read_manifest()
    assert after.final_test is not None and after.last_epoch == 4
    assert after.final_test.final_epoch == 4
    assert after.final_test.selected_epoch == after.selected_epoch
    loaded = load_checkpoint(three_epochs.epoch_dir(4), "lunar-lander")
    scenarios = held_out_scenarios("lunar-lander", config.final_test_set_size)
    played = evaluate("lunar-lander", loaded.policy, scenarios, loaded.options(), 8)
    assert after.final_test.final == played  # epoch 4's policy, not epoch 3's
