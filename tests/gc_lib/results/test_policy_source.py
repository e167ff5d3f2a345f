"""A warm start's source, checked against the run it is to start and recorded as loaded
(`gc_lib.results.policy_source.warm_start`)."""

from __future__ import annotations

from pathlib import Path

import pytest

from gc_lib.results.policy_source import PolicySourceError, warm_start
from gc_lib.results.run_store import RunStore
from gc_lib.rl.training import initial_checkpoint
from schemas.naming import experiment_name
from schemas.presets import build_config
from schemas.results import RunManifest


def _run_with_epoch_zero(root: Path, benchmark: str) -> RunStore:
    """A run directory holding its untrained agent as epoch 0 (what any run starts with)."""
    config = build_config(benchmark, "smoke")
    store = RunStore(root)
    initial_checkpoint(config, store.epoch_dir(0))
    manifest = RunManifest(
        config=config, mlflow_run_id="a1b2", experiment_name=experiment_name(benchmark)
    )
    store.write_manifest(manifest)
    return store


def test_a_source_run_of_another_benchmark_is_refused_even_with_equal_spaces(tmp_path) -> None:
    """BipedalWalker Hardcore and System share their spaces: only the source's run says which
    benchmark its policy learnt."""
    source = _run_with_epoch_zero(tmp_path / "hardcore", "bipedal-walker-hardcore")
    config = build_config(
        "bipedal-walker-system", "smoke", overrides={"init_from": str(source.epoch_dir(0))}
    )
    with pytest.raises(
        PolicySourceError,
        match=r"^init_from: .*hardcore/epochs/0000 was trained on bipedal-walker-hardcore; this "
        r"run trains on bipedal-walker-system$",
    ):
        warm_start(config)


def test_the_record_names_the_epoch_its_run_and_that_runs_config(tmp_path) -> None:
    source = _run_with_epoch_zero(tmp_path / "run", "lunar-lander")
    by_epoch = build_config(
        "lunar-lander", "smoke", overrides={"init_from": str(source.epoch_dir(0))}
    )
    record = warm_start(by_epoch)
    assert record is not None
    assert record.source == str(source.epoch_dir(0).resolve())
    assert (record.mlflow_run_id, record.epoch) == ("a1b2", 0)
    assert record.config_hash == source.read_manifest().config.config_hash()
    # a run directory stands for its selected epoch (epoch 0 here: nothing committed)
    with pytest.raises(PolicySourceError, match=r"^init_from: .*run has no committed epoch"):
        warm_start(by_epoch.model_copy(update={"init_from": str(source.root)}))
    # a loose policy folder has no run to name
    loose = tmp_path / "loose"
    loose.mkdir()
    (loose / "policy.zip").write_bytes(source.policy_path(0).read_bytes())
    record = warm_start(by_epoch.model_copy(update={"init_from": str(loose)}))
    assert record is not None and (record.mlflow_run_id, record.epoch) == (None, None)
    assert warm_start(by_epoch.model_copy(update={"init_from": None})) is None
