"""Collecting a run's failures for the failure archive (`schemas.archive`).

Each committed epoch contributes its curriculum (realised scenarios, all failed by the frozen
policy of the epoch before) and the test scenarios its policy failed
(``epochs/NNNN/test_failures.json``). A gate plays the archive less the test failures of the two
policies it compares (`gate_scenarios`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from gc_lib.results.run_store import RunStore
from schemas.archive import ArchiveEntry, FailureArchive
from schemas.genome import Genome


def run_failures(store: RunStore) -> list[ArchiveEntry]:
    """Every failing scenario of the run's committed epochs, in epoch order.

    Args:
        store: the run directory.
    """
    manifest = store.read_manifest()
    test_set = store.read_test_set()
    source = str(store.root.resolve())
    entries: list[ArchiveEntry] = []
    for record in manifest.epochs:
        epoch = record.epoch
        if store.curriculum_path(epoch).exists():
            for scenario in store.read_curriculum(epoch).scenarios:
                entries.append(
                    ArchiveEntry(scenario=scenario, source=source, epoch=epoch, kind="curriculum")
                )
        for index in store.read_test_failures(epoch):
            entries.append(
                ArchiveEntry(scenario=test_set[index], source=source, epoch=epoch, kind="test")
            )
    return entries


def gate_scenarios(
    archive: FailureArchive, policies: Sequence[tuple[str | None, int]]
) -> tuple[list[Genome], int]:
    """The archive scenarios a gate plays, and how many it leaves out: the test failures of
    each compared policy itself (``kind`` test, found by its run at its epoch). A policy fails
    every one of its own test failures (deterministic replay), the other policy fewer by
    chance alone, so they could only count for the other side.

    Args:
        archive: the failure archive.
        policies: (run directory, epoch) of each policy (run directory None: unknown, nothing
            of it left out).
    """
    own = [(Path(run_dir).resolve(), epoch) for run_dir, epoch in policies if run_dir is not None]

    def of_a_policy(entry: ArchiveEntry) -> bool:
        return entry.kind == "test" and any(
            entry.epoch == epoch and Path(entry.source).resolve() == run_dir
            for run_dir, epoch in own
        )

    played = [entry.scenario for entry in archive.entries if not of_a_policy(entry)]
    return played, len(archive.entries) - len(played)
