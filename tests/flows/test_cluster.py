"""The local Dask cluster a comparison starts runs without Dask's diagnostics, in its worker
processes and in the process that hosts its scheduler and nannies."""

from __future__ import annotations

import ast
import os
import re
import subprocess
import sys
from pathlib import Path

import dask.config
from distributed import get_worker
from prefect import flow, task

from flows.cluster import LOCAL_CLUSTER_SETTINGS, dask_runner, local_cluster_settings

KEYS = list(LOCAL_CLUSTER_SETTINGS)


@task
def worker_settings() -> tuple[str, dict[str, object]]:
    """On a Dask worker: its name and the settings it runs with."""
    return get_worker().name, {key: dask.config.get(key) for key in KEYS}


@flow
def probe() -> list[tuple[str, dict[str, object]]]:
    return [f.result() for f in [worker_settings.submit() for _ in range(6)]]


def test_local_cluster_workers_run_with_the_settings_and_only_inside() -> None:
    runner = probe.with_options(task_runner=dask_runner(2, None))
    with local_cluster_settings(None):
        assert {key: dask.config.get(key) for key in KEYS} == LOCAL_CLUSTER_SETTINGS
        tuned = runner()
    assert all(settings == LOCAL_CLUSTER_SETTINGS for _, settings in tuned)
    assert dask.config.get("distributed.worker.profile.enabled") is True  # restored on exit

    default = runner()  # a cluster started outside runs with Dask's defaults
    assert {s["distributed.worker.profile.enabled"] for _, s in default} == {True}
    assert {s["distributed.admin.tick.interval"] for _, s in default} == {"20ms"}


def test_an_existing_cluster_is_left_its_own_settings() -> None:
    with local_cluster_settings("tcp://10.0.0.7:8786"):
        assert dask.config.get("distributed.worker.profile.enabled") is True
        assert dask.config.get("distributed.admin.tick.interval") == "20ms"


def test_the_worker_environment_docs_scaling_gives_is_the_local_clusters_settings() -> None:
    """docs/scaling.md tells the owner of a cluster which environment gives their workers the
    local cluster's settings: a process started with it has exactly those."""
    docs = (Path(__file__).parents[2] / "docs" / "scaling.md").read_text()
    assignments = dict(a.split("=", 1) for a in re.findall(r"DASK_[A-Z_]+=[^\s`]+", docs))
    assert len(assignments) == len(LOCAL_CLUSTER_SETTINGS)
    read = subprocess.run(
        [sys.executable, "-c", f"import dask.config as c; print(repr([c.get(k) for k in {KEYS}]))"],
        env={**os.environ, **assignments},
        capture_output=True,
        text=True,
        check=True,
    )
    assert ast.literal_eval(read.stdout.strip()) == list(LOCAL_CLUSTER_SETTINGS.values())
