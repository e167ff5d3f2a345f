"""A run's record keeps the actors of its last and selected policies, and re-scores to the
run's own final test with one command (`gcurriculum evaluate --checkpoint RECORD`)."""

from __future__ import annotations

import json
from pathlib import Path

from experiments.records import keep_records
from flows.genetic_curriculum import genetic_curriculum
from gc_lib.results.run_store import RunStore
from schemas.presets import build_config
from schemas.results import EvaluationResult
from tests.cli import invoke_cli


def test_a_kept_record_rescores_to_its_final_test(mlflow_store: Path) -> None:
    overrides = {"epochs": 3, "final_test_set_size": 16}
    config = build_config("lunar-lander", "smoke", method="base", overrides=overrides)
    genetic_curriculum(config, str(mlflow_store / "run"), register_model=False)
    store = RunStore(mlflow_store / "run")
    keep_records([store.summary()], mlflow_store / "records")
    kept = RunStore(mlflow_store / "records" / "run")
    manifest = kept.read_manifest()
    final = manifest.final_test
    assert final is not None
    ends = {manifest.last_epoch, final.selected_epoch}
    assert {e for e in range(4) if kept.actor_path(e).exists()} == ends
    assert not list(kept.root.rglob("*.zip")) and not list(kept.root.rglob("*.pkl"))
    for where, expected in (
        (kept.epoch_dir(manifest.last_epoch), final.final),
        (kept.root, final.selected),  # a record stands for its selected epoch
    ):
        result = invoke_cli(
            "evaluate", "--checkpoint", str(where), "--episodes", "16", "--json", cwd=mlflow_store
        )
        assert result.returncode == 0, result.stderr
        assert EvaluationResult.model_validate(json.loads(result.stdout)) == expected
