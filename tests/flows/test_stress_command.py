"""``gcurriculum stress`` as a user runs it: on a policy checkpoint, the GA and random search
each take their step budget on every seed; the record, the table and the failing scenarios are
written, each failure replays as a failure, and the MLflow run holds the same figures. A bad
input is one line, exit code 2, nothing written."""

from __future__ import annotations

import re
from pathlib import Path

from mlflow import MlflowClient

from gc_lib.rl.training import initial_checkpoint
from schemas import Curriculum
from schemas.presets import build_config
from schemas.stress import StressReport
from tests.cli import invoke_cli, run_cli


def test_a_stress_test_keeps_replayable_failures_and_logs_its_figures(mlflow_store: Path) -> None:
    config = build_config("lunar-lander", "smoke", method="base")
    initial_checkpoint(config, mlflow_store / "untrained")
    policy = mlflow_store / "untrained"
    shown = run_cli(
        "stress", "--checkpoint", str(policy), "--budget", "600", "--seeds", "2",
        "--preset", "smoke", "--out", "st", cwd=mlflow_store, tracking=mlflow_store / "mlflow.db",
    )  # fmt: skip
    assert shown.returncode == 0, shown.stderr
    report = StressReport.model_validate_json((mlflow_store / "st" / "stress.json").read_text())
    assert report.seeds == [0, 1] and report.population_size == 8
    assert [(s.searcher, s.seed) for s in report.searches] == [
        ("ga", 0),
        ("random", 0),
        ("ga", 1),
        ("random", 1),
    ]
    assert all(s.env_steps >= 600 and s.failures > 0 for s in report.searches)
    for search in report.searches:  # lineages: the failures' distinct seeds, as kept
        kept = Curriculum.model_validate_json(
            (mlflow_store / "st" / search.failures_file).read_text()
        )
        assert len(kept.genomes) == search.failures
        assert search.lineages == len({g.seed for g in kept.genomes}) <= search.failures
        if search.searcher == "random":
            assert search.lineages == search.failures
    assert (mlflow_store / "st" / "stress.md").read_text() in shown.stdout
    first = report.searches[0]
    replayed = invoke_cli(
        "replay", str(mlflow_store / "st" / first.failures_file), "--index", "0",
        "--checkpoint", str(policy), cwd=mlflow_store,
    )  # fmt: skip
    assert replayed.returncode == 0, replayed.stderr
    assert re.search(r"failure\s*│\s*True", replayed.stdout), replayed.stdout
    run_id = shown.stdout.split("stress test MLflow run id ")[1].split()[0]
    run = MlflowClient(f"sqlite:///{mlflow_store / 'mlflow.db'}").get_run(run_id)
    assert run.data.tags["kind"] == "stress" and run.data.params["env_step_budget"] == "600"
    history = MlflowClient(f"sqlite:///{mlflow_store / 'mlflow.db'}").get_metric_history(
        run_id, "stress/random_failures"
    )
    assert sorted((m.step, m.value) for m in history) == [
        (s.seed, s.failures) for s in report.searches if s.searcher == "random"
    ]
    lineages = MlflowClient(f"sqlite:///{mlflow_store / 'mlflow.db'}").get_metric_history(
        run_id, "stress/ga_lineages"
    )
    assert sorted((m.step, m.value) for m in lineages) == [
        (s.seed, s.lineages) for s in report.searches if s.searcher == "ga"
    ]


def test_bad_stress_input_is_one_line_and_writes_nothing(tmp_path: Path) -> None:
    for args, message, cli in (
        (["--checkpoint", "nowhere"], "checkpoint: nowhere does not exist", run_cli),
        (["--checkpoint", "x", "--preset", "huge"], "preset: unknown preset 'huge'", invoke_cli),
    ):
        result = cli("stress", *args, "--out", "st", cwd=tmp_path)
        assert result.returncode == 2, (args, result.stdout)
        assert message in result.stderr, (args, result.stderr)
        assert list(tmp_path.iterdir()) == [], args
