"""The failure archive in MLflow: experiment ``gcurriculum-<benchmark>-failure-archive``, one
run per version (metrics ``version``, ``size``; artifact ``archive.json``). The newest complete
version is the archive; older ones stay readable (the newest ``keep`` of them), so every gate
decision names the version it used.

Writes are safe: an update (load, add, save) holds a lock for the benchmark's archive, and a
version counts only once its ``archive.json`` is logged and the run is tagged ``complete``, so a
save killed half-way leaves the previous version the one loaded. The lock (`tasks.locks`) is
held by the Prefect server where there is one (every writer of a tracking server meets there:
the host CLI, the compose worker, a cluster's tasks), else a file lock on this machine.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from gc_lib.results.failure_archive import run_failures
from gc_lib.results.run_store import RunStore
from schemas.archive import DEFAULT_ARCHIVE_CAP, ArchiveEntry, FailureArchive
from schemas.naming import archive_experiment_name
from tasks.locks import lock
from tasks.tracking import client, experiment_id

ARTIFACT = "archive.json"
COMPLETE = "complete"
"""Tag set on a version's run once its archive.json is logged (a version without it is a
save that did not finish, never loaded)."""
KEEP_VERSIONS = 20


def _experiment(benchmark: str, create: bool) -> str | None:
    mlflow_client = client()
    name = archive_experiment_name(benchmark)
    if not create:
        found = mlflow_client.get_experiment_by_name(name)
        return None if found is None else found.experiment_id
    note = f"Versions of the {benchmark} failure archive: one run each, archive.json."
    return experiment_id(mlflow_client, name, note)


def _versions(benchmark: str) -> list:
    """The complete versions' runs, newest first."""
    experiment = _experiment(benchmark, create=False)
    if experiment is None:
        return []
    return client().search_runs(
        [experiment], filter_string=f"tags.{COMPLETE} = 'true'", order_by=["metrics.version DESC"]
    )


def load_archive(benchmark: str, cap: int = DEFAULT_ARCHIVE_CAP) -> FailureArchive:
    """The newest complete version (an empty archive of version 0 before the first)."""
    runs = _versions(benchmark)
    if not runs:
        return FailureArchive(benchmark=benchmark, cap=cap)  # type: ignore[arg-type]
    with tempfile.TemporaryDirectory() as tmp:
        path = client().download_artifacts(runs[0].info.run_id, ARTIFACT, tmp)
        archive = FailureArchive.model_validate_json(Path(path).read_text())
    return archive.model_copy(update={"cap": cap})


def save_archive(archive: FailureArchive, note: str, keep: int = KEEP_VERSIONS) -> str:
    """Log ``archive`` as a new version, complete only once all of it is logged; delete the
    versions beyond the newest ``keep``. The MLflow run id."""
    mlflow_client = client()
    experiment = _experiment(archive.benchmark, create=True)
    assert experiment is not None
    run = mlflow_client.create_run(
        experiment,
        run_name=f"archive-v{archive.version}",
        tags={"benchmark": archive.benchmark, "version": str(archive.version), "note": note},
    )
    run_id = run.info.run_id
    mlflow_client.log_metric(run_id, "version", archive.version)
    mlflow_client.log_metric(run_id, "size", len(archive.entries))
    mlflow_client.log_param(run_id, "cap", archive.cap)
    mlflow_client.log_text(run_id, archive.model_dump_json(), ARTIFACT)
    mlflow_client.set_tag(run_id, COMPLETE, "true")
    mlflow_client.set_terminated(run_id)
    for old in _versions(archive.benchmark)[keep:]:
        mlflow_client.delete_run(old.info.run_id)
    return run_id


def add_runs(
    benchmark: str,
    run_dirs: list[str | Path],
    cap: int = DEFAULT_ARCHIVE_CAP,
    keep: int = KEEP_VERSIONS,
) -> FailureArchive:
    """Add the failures of these runs to the benchmark's archive (`add_entries`)."""
    entries = [e for d in run_dirs for e in run_failures(RunStore(d))]
    return add_entries(benchmark, entries, ", ".join(str(d) for d in run_dirs), cap, keep)


def add_entries(
    benchmark: str,
    entries: list[ArchiveEntry],
    note: str,
    cap: int = DEFAULT_ARCHIVE_CAP,
    keep: int = KEEP_VERSIONS,
) -> FailureArchive:
    """Add ``entries`` to the benchmark's archive (a new version if any is new), under the
    archive's lock (`tasks.locks`: every writer of the store, on the Prefect server where
    there is one), so that no two writers save the same version."""
    with lock(archive_experiment_name(benchmark)):
        archive = load_archive(benchmark, cap)
        updated = archive.add(entries)
        if updated.version != archive.version:
            save_archive(updated, note=note, keep=keep)
    return updated
