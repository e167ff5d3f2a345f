"""The failure archive in MLflow: deduplicated and capped, saved complete or not at all, old
versions pruned."""

from __future__ import annotations

from pathlib import Path

from mlflow import MlflowClient

from gc_lib.rl.scenarios import held_out_scenarios
from schemas.archive import ArchiveEntry, FailureArchive
from tasks import archive_store, tracking


def test_a_killed_archive_save_leaves_the_previous_version_loaded(mlflow_store: Path) -> None:
    genomes = held_out_scenarios("lunar-lander", 4)
    entries = [ArchiveEntry(scenario=g, source="r", epoch=1, kind="test") for g in genomes]
    first = FailureArchive(benchmark="lunar-lander").add(entries[:2])
    archive_store.save_archive(first, note="first")
    # a second save killed after its run and metrics, before archive.json and the tag
    client = MlflowClient(tracking.tracking_uri())
    experiment = client.get_experiment_by_name("gcurriculum-lunar-lander-failure-archive")
    run = client.create_run(experiment.experiment_id, run_name="archive-v2")
    client.log_metric(run.info.run_id, "version", 2)
    loaded = archive_store.load_archive("lunar-lander")
    assert loaded.version == 1 and loaded.scenarios == genomes[:2]
    second = loaded.add(entries)
    archive_store.save_archive(second, note="second", keep=1)
    assert archive_store.load_archive("lunar-lander").version == 2
    kept = client.search_runs([experiment.experiment_id], filter_string="tags.complete = 'true'")
    assert [r.data.metrics["version"] for r in kept] == [2]  # older versions pruned


def test_archive_dedupes_and_caps_newest_first() -> None:
    genomes = [held_out_scenarios("lunar-lander", 5)[i] for i in range(5)]
    entries = [ArchiveEntry(scenario=g, source="r", epoch=1, kind="test") for g in genomes]
    archive = FailureArchive(benchmark="lunar-lander", cap=3).add(entries[:2])
    assert archive.version == 1 and len(archive.entries) == 2
    archive = archive.add(entries)  # 2 known, 3 new; cap 3 keeps the newest
    assert archive.version == 2 and archive.scenarios == genomes[2:]
    assert archive.add(entries[2:]) is archive
    curriculum = archive.as_curriculum()
    assert curriculum.genomes == curriculum.realised == genomes[2:]
