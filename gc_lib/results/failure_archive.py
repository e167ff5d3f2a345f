"""Collecting a run's failures for the failure archive (`schemas.archive`).

Each committed epoch contributes its curriculum (realised scenarios, all failed by the frozen
policy of the epoch before) and the test scenarios its policy failed
(``epochs/NNNN/test_failures.json``).
"""

from __future__ import annotations

from gc_lib.results.run_store import RunStore
from schemas.archive import ArchiveEntry


def run_failures(store: RunStore) -> list[ArchiveEntry]:
    """Every failing scenario of the run's committed epochs, in epoch order.

    Args:
        store: the run directory.
    """
    manifest = store.read_manifest()
    test_set = store.read_test_set()
    entries: list[ArchiveEntry] = []
    for record in manifest.epochs:
        epoch = record.epoch
        if store.curriculum_path(epoch).exists():
            for scenario in store.read_curriculum(epoch).scenarios:
                entries.append(
                    ArchiveEntry(
                        scenario=scenario, source=str(store.root), epoch=epoch, kind="curriculum"
                    )
                )
        for index in store.read_test_failures(epoch):
            entries.append(
                ArchiveEntry(
                    scenario=test_set[index], source=str(store.root), epoch=epoch, kind="test"
                )
            )
    return entries
