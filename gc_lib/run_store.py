"""The run directory: where every epoch's outputs land before the next epoch starts.

Layout::

    RUN_DIR/
      manifest.json          config, MLflow run id, committed epochs (written last, atomically)
      test_set.json          the held-out test scenarios (fixed per benchmark and size)
      validation_set.json    the held-out validation scenarios (selects the deployed epoch)
      epochs/0000/           the untrained agent (policy.zip, policy.buffer.pkl)
      epochs/0001/           curriculum.json, ga_stats.json, policy.zip, policy.buffer.pkl,
                             train_stats.json, evaluation.json (and search_state.json for
                             methods with state across epochs: SPDL, FPO, POET)
      ...

An epoch counts only once the manifest lists it; everything after the last committed epoch is
redone on resume, starting from that epoch's checkpoint. Only the newest committed epoch keeps
its replay buffers (the ones resume needs); older ones are pruned.
"""

from __future__ import annotations

import fcntl
import json
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from gc_lib.agents import BUFFER_SUFFIX, POLICY_FILE
from schemas import Curriculum, Genome
from schemas.results import EpochRecord, RunManifest, RunSummary


class RunDirBusy(RuntimeError):
    """Another process is training in this run directory."""


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and a rename."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def write_genomes(path: Path, genomes: list[Genome]) -> None:
    """One genome per line (JSON lines), atomically."""
    write_atomic(path, "".join(g.model_dump_json() + "\n" for g in genomes))


def read_genomes(path: Path) -> list[Genome]:
    return [Genome.model_validate_json(line) for line in path.read_text().splitlines() if line]


class RunStore:
    """Paths and atomic reads / writes of one run directory."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)

    @property
    def manifest_path(self) -> Path:
        return self.root / "manifest.json"

    @property
    def test_set_path(self) -> Path:
        return self.root / "test_set.json"

    def epoch_dir(self, epoch: int) -> Path:
        return self.root / "epochs" / f"{epoch:04d}"

    def curriculum_path(self, epoch: int) -> Path:
        return self.epoch_dir(epoch) / "curriculum.json"

    def policy_path(self, epoch: int) -> Path:
        return self.epoch_dir(epoch) / POLICY_FILE

    @contextmanager
    def lock(self, wait: bool = False) -> Iterator[None]:
        """Hold the run directory exclusively.

        A second process gets `RunDirBusy` at once, or with ``wait`` blocks until the first
        releases it.
        """
        self.root.mkdir(parents=True, exist_ok=True)
        with open(self.root / ".lock", "w") as handle:
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
            except BlockingIOError:
                raise RunDirBusy(f"{self.root} is in use by another training process") from None
            try:
                yield
            finally:
                fcntl.flock(handle, fcntl.LOCK_UN)

    def check_free(self, wait: bool = False) -> None:
        """Raise `RunDirBusy` if another process holds the lock (``wait``: until it lets go)."""
        with self.lock(wait):
            pass

    def exists(self) -> bool:
        return self.manifest_path.exists()

    def read_manifest(self) -> RunManifest:
        return RunManifest.load(self.manifest_path)

    def write_manifest(self, manifest: RunManifest) -> None:
        write_atomic(self.manifest_path, manifest.model_dump_json(indent=2))

    def write_model(self, path: Path, model: BaseModel) -> None:
        write_atomic(path, model.model_dump_json())

    def write_curriculum(self, curriculum: Curriculum) -> Path:
        path = self.curriculum_path(curriculum.epoch)
        write_atomic(path, curriculum.to_json())
        return path

    def read_curriculum(self, epoch: int) -> Curriculum:
        return Curriculum.load(self.curriculum_path(epoch))

    def search_state_path(self, epoch: int) -> Path:
        return self.epoch_dir(epoch) / "search_state.json"

    def read_search_state(self, epoch: int) -> dict[str, Any] | None:
        """A method's state after ``epoch`` (None before its first epoch)."""
        path = self.search_state_path(epoch)
        return json.loads(path.read_text()) if path.exists() else None

    def write_search_state(self, epoch: int, state: dict[str, Any]) -> None:
        write_atomic(self.search_state_path(epoch), json.dumps(state))

    @property
    def validation_set_path(self) -> Path:
        return self.root / "validation_set.json"

    def write_test_set(self, genomes: list[Genome]) -> None:
        write_genomes(self.test_set_path, genomes)

    def read_test_set(self) -> list[Genome]:
        return read_genomes(self.test_set_path)

    def write_validation_set(self, genomes: list[Genome]) -> None:
        write_genomes(self.validation_set_path, genomes)

    def read_validation_set(self) -> list[Genome]:
        """The validation scenarios (empty for a run without a validation set)."""
        if not self.validation_set_path.exists():
            return []
        return read_genomes(self.validation_set_path)

    def summary(self) -> RunSummary:
        """The run as a `RunSummary` (what the training flow returns), from its manifest."""
        manifest = self.read_manifest()
        return RunSummary(
            benchmark=manifest.config.benchmark,
            method=manifest.config.method,
            label=manifest.config.name,
            seed=manifest.config.seed,
            run_dir=str(self.root),
            mlflow_run_id=manifest.mlflow_run_id,
            experiment_name=manifest.experiment_name,
            model_uri=manifest.registered_model,
            epochs=manifest.epochs,
            final_test=manifest.final_test,
        )

    def commit_epoch(self, record: EpochRecord) -> RunManifest:
        """Append ``record`` to the manifest, then prune replay buffers older than it."""
        manifest = self.read_manifest()
        if record.epoch != manifest.last_epoch + 1:
            raise ValueError(
                f"epoch {record.epoch} cannot follow committed epoch {manifest.last_epoch}"
            )
        manifest.epochs.append(record)
        self.write_manifest(manifest)
        for epoch in range(record.epoch):
            for buffer in self.epoch_dir(epoch).glob(f"*{BUFFER_SUFFIX}"):
                buffer.unlink()
        return manifest
