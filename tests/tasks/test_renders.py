"""Failure renders: a scenario that cannot be rendered is skipped, the others still logged."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
from mlflow import MlflowClient

from gc_lib.rl.rollout import RolloutPool
from gc_lib.rl.scenarios import ScenarioSampler
from tasks import tracking
from tasks.renders import render_failures


def test_one_failed_render_does_not_drop_the_others(mlflow_store: Path, engines_off) -> None:
    calls = {"n": 0}

    def fails_first(observations: np.ndarray) -> np.ndarray:
        calls["n"] += 1
        if calls["n"] == 1:
            raise RuntimeError("no display for this one")
        return engines_off(observations)

    genomes = [ScenarioSampler("lunar-lander").genome(seed) for seed in range(3)]
    with RolloutPool("lunar-lander", 3, max_episode_steps=60) as pool:
        results = pool.run(genomes, engines_off)
    client = MlflowClient(tracking.tracking_uri())
    experiment = client.create_experiment("renders")
    run_id = client.create_run(experiment).info.run_id
    failures = [(index, result.genome) for index, result in enumerate(results)]
    logged = render_failures(
        run_id, 4, fails_first, failures, {"max_episode_steps": 60}, logging.getLogger("test")
    )
    assert logged == 2
    names = sorted(a.path for a in client.list_artifacts(run_id, "renders/epoch_0004"))
    assert names == [f"renders/epoch_0004/test_{i:04d}_{results[i].outcome}.gif" for i in (1, 2)]
