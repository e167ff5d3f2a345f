"""The run directory: where every epoch's outputs land before the next epoch starts.

This module is the only owner of the layout (everything else asks it for paths), which is why
it holds every file of a run, its lock, its commits and its rollback in one place.

Layout::

    RUN_DIR/
      manifest.json          config, MLflow run id, committed epochs (written last, atomically)
      test_set.json          the held-out test scenarios (fixed per benchmark and size)
      validation_set.json    the held-out validation scenarios (selects the deployed epoch)
      epochs/0000/           the untrained agent (policy.zip, policy.buffer.pkl)
      epochs/0001/           curriculum.json, ga_stats.json, policy.zip, policy.buffer.pkl,
                             train_stats.json, test_failures.json (which test scenarios
                             failed), and search_state.json for methods with state across
                             epochs (SPDL, FPO, POET); the evaluation goes into the manifest's
                             epoch record, built from these stats; curriculum_retest.json
                             for GC-family methods (the curriculum replayed by the policy
                             before and after training on it)
      ...

An epoch counts only once the manifest lists it; everything after the last committed epoch is
redone on resume, starting from that epoch's checkpoint. The newest two committed epochs keep
their replay buffers (resume needs the newest; ``resume --from-epoch`` can fall back to the one
before it); older ones are pruned. Every file is replaced durably (`gc_lib.system.durable`).
"""

from __future__ import annotations

import fcntl
import json
import pickle
import shutil
import time
import zipfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError

from gc_lib.rl.checkpoint_files import ACTOR_FILE, BUFFER_SUFFIX, POLICY, POLICY_FILE
from gc_lib.system.durable import write_atomic
from schemas import Curriculum, Genome
from schemas.presets import format_validation_error
from schemas.results import (
    CurriculumRetest,
    EpochRecord,
    EvaluationResult,
    RunManifest,
    RunSummary,
    SearchStats,
    TrainStats,
)

_Loaded = TypeVar("_Loaded")

KEPT_BUFFERS = 2
"""Committed epochs whose replay buffers are kept: the newest (resume) and the one before it
(``gcurriculum resume --from-epoch``, when the newest checkpoint is damaged)."""


class RunDirBusy(RuntimeError):
    """Another process is training in this run directory."""


class RollbackError(ValueError):
    """A rollback asked for an epoch that cannot be continued from."""


class CheckpointError(ValueError):
    """A committed epoch's files cannot be read; the message says how to recover."""


class RunDirError(ValueError):
    """A run directory's manifest is missing or unreadable (the message is one line)."""


def write_genomes(path: Path, genomes: list[Genome]) -> None:
    """One genome per line (JSON lines), atomically.

    Args:
        path: the file.
        genomes: the genomes, in order.
    """
    write_atomic(path, "".join(g.model_dump_json() + "\n" for g in genomes))


def read_genomes(path: Path) -> list[Genome]:
    """The genomes of a `write_genomes` file, in order.

    Args:
        path: the file.
    """
    return [Genome.model_validate_json(line) for line in path.read_text().splitlines() if line]


def _read_record(path: Path, load: Callable[[Path], _Loaded], missing: str) -> _Loaded:
    """``load(path)``, or `RunDirError` in one line: ``missing`` if there is no such file, else
    the file's name and why it cannot be read (not JSON, not the record, unreadable)."""
    try:
        return load(path)
    except FileNotFoundError:
        raise RunDirError(missing) from None
    except ValidationError as error:
        raise RunDirError(f"{path}: {format_validation_error(error)}") from None
    except (OSError, ValueError) as error:  # UnicodeDecodeError is one
        raise RunDirError(f"{path}: cannot be read ({error})") from None


class RunStore:
    """Paths and atomic reads / writes of one run directory.

    Args:
        root: the run directory (it need not exist yet).
    """

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)

    @property
    def manifest_path(self) -> Path:
        return self.root / "manifest.json"

    @property
    def epochs_table_path(self) -> Path:
        """A kept record's per-epoch table, for a person (`experiments.records.keep_records`)."""
        return self.root / "epochs.md"

    @property
    def test_set_path(self) -> Path:
        return self.root / "test_set.json"

    def epoch_dir(self, epoch: int) -> Path:
        """Epoch ``epoch``'s directory (``epochs/NNNN``).

        Args:
            epoch: the epoch (0: the untrained agent).
        """
        return self.root / "epochs" / f"{epoch:04d}"

    @classmethod
    def holding(cls, checkpoint: Path) -> tuple[RunStore, int] | None:
        """The run directory ``checkpoint`` is an epoch directory of, and that epoch (None: it
        is not one, e.g. a loose policy folder).

        Args:
            checkpoint: a checkpoint directory.
        """
        epochs = checkpoint.parent
        if epochs.name != "epochs" or not checkpoint.name.isdigit():
            return None
        store = cls(epochs.parent)
        return (store, int(checkpoint.name)) if store.exists() else None

    def curriculum_path(self, epoch: int) -> Path:
        """Epoch ``epoch``'s ``curriculum.json``.

        Args:
            epoch: the epoch.
        """
        return self.epoch_dir(epoch) / "curriculum.json"

    def policy_path(self, epoch: int) -> Path:
        """Epoch ``epoch``'s ``policy.zip``.

        Args:
            epoch: the epoch.
        """
        return self.epoch_dir(epoch) / POLICY_FILE

    def actor_path(self, epoch: int) -> Path:
        """Where a record keeps the actor of ``epoch``'s policy (`gc_lib.rl.actor_file`).

        Args:
            epoch: the epoch.
        """
        return self.epoch_dir(epoch) / ACTOR_FILE

    @contextmanager
    def lock(self, wait: bool = False) -> Iterator[None]:
        """Hold the run directory exclusively.

        A second process gets `RunDirBusy` at once, or with ``wait`` blocks until the first
        releases it.

        Args:
            wait: block until the lock is free (False: `RunDirBusy` at once).
        """
        created = not self.root.exists()
        self.root.mkdir(parents=True, exist_ok=True)
        with open(self.root / ".lock", "w") as handle:
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
            except BlockingIOError:
                raise RunDirBusy(f"{self.root} is in use by another training process") from None
            try:
                yield
            finally:
                if created and not self.exists():
                    # made here and no run came of it (refused, or failed before its
                    # manifest): no half-made run directory is left behind
                    shutil.rmtree(self.root, ignore_errors=True)
                fcntl.flock(handle, fcntl.LOCK_UN)

    def check_free(self, wait: bool = False) -> None:
        """Raise `RunDirBusy` if another process holds the lock (``wait``: until it lets go).

        Args:
            wait: block until the lock is free (False: `RunDirBusy` at once).
        """
        with self.lock(wait):
            pass

    def exists(self) -> bool:
        return self.manifest_path.exists()

    def read_manifest(self) -> RunManifest:
        """The manifest; `RunDirError` (one line, naming the file) if missing or unreadable."""
        missing = f"run_dir: no manifest.json in {self.root}"
        return _read_record(self.manifest_path, RunManifest.load, missing)

    def write_manifest(self, manifest: RunManifest) -> None:
        """Replace the manifest durably.

        Args:
            manifest: the run's manifest.
        """
        write_atomic(self.manifest_path, manifest.model_dump_json(indent=2))

    def write_model(self, path: Path, model: BaseModel) -> None:
        """Write a record as JSON into ``path`` durably.

        Args:
            path: the file.
            model: the record.
        """
        write_atomic(path, model.model_dump_json())

    def write_curriculum(self, curriculum: Curriculum) -> Path:
        """Write the curriculum into its epoch's ``curriculum.json`` durably; returns that path.

        Args:
            curriculum: an epoch's curriculum.
        """
        path = self.curriculum_path(curriculum.epoch)
        write_atomic(path, curriculum.to_json())
        return path

    def read_curriculum(self, epoch: int) -> Curriculum:
        """Epoch ``epoch``'s curriculum; `RunDirError` (one line, naming the file) if it is
        missing or unreadable.

        Args:
            epoch: the epoch.
        """
        path = self.curriculum_path(epoch)
        return _read_record(path, Curriculum.load, f"run_dir: {path} is missing")

    def search_state_path(self, epoch: int) -> Path:
        """Epoch ``epoch``'s ``search_state.json``.

        Args:
            epoch: the epoch.
        """
        return self.epoch_dir(epoch) / "search_state.json"

    def read_search_state(self, epoch: int) -> dict[str, Any] | None:
        """A method's state after ``epoch`` (None before its first epoch).

        Args:
            epoch: the epoch.
        """
        path = self.search_state_path(epoch)
        return json.loads(path.read_text()) if path.exists() else None

    def write_search_state(self, epoch: int, state: dict[str, Any]) -> None:
        """Write a method's state after ``epoch`` durably.

        Args:
            epoch: the epoch.
            state: the state, JSON-ready.
        """
        write_atomic(self.search_state_path(epoch), json.dumps(state))

    @property
    def validation_set_path(self) -> Path:
        return self.root / "validation_set.json"

    def write_test_set(self, genomes: list[Genome]) -> None:
        """Write the test scenarios (``test_set.json``).

        Args:
            genomes: the scenarios, in order.
        """
        write_genomes(self.test_set_path, genomes)

    def read_test_set(self) -> list[Genome]:
        return read_genomes(self.test_set_path)

    def write_validation_set(self, genomes: list[Genome]) -> None:
        """Write the validation scenarios (``validation_set.json``).

        Args:
            genomes: the scenarios, in order.
        """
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

    def ga_stats_path(self, epoch: int) -> Path:
        """Epoch ``epoch``'s ``ga_stats.json``.

        Args:
            epoch: the epoch.
        """
        return self.epoch_dir(epoch) / "ga_stats.json"

    def train_stats_path(self, epoch: int) -> Path:
        """Epoch ``epoch``'s ``train_stats.json``.

        Args:
            epoch: the epoch.
        """
        return self.epoch_dir(epoch) / "train_stats.json"

    def test_failures_path(self, epoch: int) -> Path:
        """Epoch ``epoch``'s ``test_failures.json``.

        Args:
            epoch: the epoch.
        """
        return self.epoch_dir(epoch) / "test_failures.json"

    def write_test_failures(self, epoch: int, indices: list[int]) -> None:
        """Which test scenarios (indices into the test set) the epoch's policy failed.

        Args:
            epoch: the epoch.
            indices: the failed scenarios' indices.
        """
        write_atomic(self.test_failures_path(epoch), json.dumps(indices))

    def read_test_failures(self, epoch: int) -> list[int]:
        """Which test scenarios (indices into the test set) the epoch's policy failed
        (empty: no file).

        Args:
            epoch: the epoch.
        """
        path = self.test_failures_path(epoch)
        return json.loads(path.read_text()) if path.exists() else []

    def curriculum_retest_path(self, epoch: int) -> Path:
        """Epoch ``epoch``'s ``curriculum_retest.json``.

        Args:
            epoch: the epoch.
        """
        return self.epoch_dir(epoch) / "curriculum_retest.json"

    def write_curriculum_retest(self, retest: CurriculumRetest) -> None:
        """The epoch's curriculum as replayed before and after training on it.

        Args:
            retest: the retest (its epoch says where it goes).
        """
        self.write_model(self.curriculum_retest_path(retest.epoch), retest)

    def read_curriculum_retest(self, epoch: int) -> CurriculumRetest | None:
        """Epoch ``epoch``'s curriculum retest (None: not retested).

        Args:
            epoch: the epoch.
        """
        path = self.curriculum_retest_path(epoch)
        return CurriculumRetest.model_validate_json(path.read_text()) if path.exists() else None

    def write_ga_stats(self, epoch: int, stats: SearchStats) -> None:
        """Write the epoch's search stats (``ga_stats.json``).

        Args:
            epoch: the epoch.
            stats: its search stats.
        """
        self.write_model(self.ga_stats_path(epoch), stats)

    def read_train_stats(self, epoch: int) -> TrainStats:
        """Epoch ``epoch``'s training stats (``train_stats.json``).

        Args:
            epoch: the epoch.
        """
        return TrainStats.model_validate_json(self.train_stats_path(epoch).read_text())

    def write_train_stats(self, epoch: int, stats: TrainStats) -> None:
        """Write the epoch's training stats (``train_stats.json``).

        Args:
            epoch: the epoch.
            stats: its training stats.
        """
        self.write_model(self.train_stats_path(epoch), stats)

    def commit_evaluation(
        self,
        epoch: int,
        evaluation: EvaluationResult,
        validation: EvaluationResult | None,
        eval_seconds: float,
        retest: CurriculumRetest | None = None,
    ) -> EpochRecord:
        """Commit ``epoch`` from its evaluation, the search and training stats on disk and the
        retest of its curriculum (GC-family epochs with one).

        Args:
            epoch: the epoch (the next after the last committed).
            evaluation: its policy on the test set.
            validation: its policy on the validation set (None: the run has none).
            eval_seconds: the evaluation's wall-clock time.
            retest: its curriculum's retest (None: none).
        """
        ga = SearchStats.model_validate_json(self.ga_stats_path(epoch).read_text())
        train = self.read_train_stats(epoch)
        manifest = self.read_manifest()
        previous = manifest.epochs[-1] if manifest.epochs else None
        previous_steps = previous.env_steps_total if previous else 0
        now = time.time()
        began = previous.committed_at_seconds if previous else None
        since = [t for t in (ga.started_at_seconds, began) if t is not None]
        record = EpochRecord(
            epoch=epoch,
            ga=ga,
            train=train,
            evaluation=evaluation,
            validation=validation,
            eval_seconds=eval_seconds,
            wall_seconds=max(0.0, now - max(since)) if since else None,
            committed_at_seconds=now,
            env_steps_total=previous_steps + ga.env_steps + train.steps + train.adversary_steps,
            curriculum_failed_again=retest.failed_again if retest else None,
        )
        self.commit_epoch(record)
        return record

    def commit_epoch(self, record: EpochRecord) -> RunManifest:
        """Append ``record`` to the manifest, then prune the replay buffers of all but the
        newest `KEPT_BUFFERS` committed epochs (what resume and a rollback need).

        Args:
            record: the next epoch's record (ValueError unless it follows the last committed).
        """
        manifest = self.read_manifest()
        if record.epoch != manifest.last_epoch + 1:
            raise ValueError(
                f"epoch {record.epoch} cannot follow committed epoch {manifest.last_epoch}"
            )
        manifest.epochs.append(record)
        self.write_manifest(manifest)
        for epoch in range(record.epoch + 1 - KEPT_BUFFERS):
            for buffer in self.epoch_dir(epoch).glob(f"*{BUFFER_SUFFIX}"):
                buffer.unlink()
        return manifest

    def has_buffers(self, epoch: int) -> bool:
        """Whether ``epoch``'s checkpoint can be trained on (its replay buffer is kept).

        Args:
            epoch: the epoch.
        """
        return (self.epoch_dir(epoch) / f"{POLICY}{BUFFER_SUFFIX}").exists()

    def reachable_epochs(self) -> list[int]:
        """Committed epochs (0: the untrained agent) a run can continue from."""
        committed = [0, *(r.epoch for r in self.read_manifest().epochs)]
        return [e for e in committed if self.has_buffers(e)]

    def verify_held_out(self, test_size: int, validation_size: int) -> None:
        """The test set (and, with ``validation_size``, the validation set) are there and whole,
        as every resumed epoch's evaluation needs them: `RunDirError` naming the file, before
        any training (a resumed epoch would otherwise train, then fail to evaluate).

        Args:
            test_size: the run's test-set size.
            validation_size: its validation-set size (0: no validation set).
        """
        wanted = [(self.test_set_path, test_size)]
        if validation_size:
            wanted.append((self.validation_set_path, validation_size))
        for path, size in wanted:
            try:
                genomes = read_genomes(path)
            except FileNotFoundError:
                raise RunDirError(
                    f"run_dir: {path} is missing: the run's held-out scenarios cannot be "
                    "replaced without changing its results; restore it from a copy of the run"
                ) from None
            except (OSError, ValueError) as error:
                reason = str(error).splitlines()[0] if str(error) else type(error).__name__
                raise RunDirError(f"run_dir: {path} cannot be read ({reason})") from None
            if len(genomes) != size:
                raise RunDirError(
                    f"run_dir: {path} holds {len(genomes)} scenarios, not the run's set"
                )

    def verify_checkpoint(self, epoch: int) -> None:
        """Load ``epoch``'s checkpoint files (policies and replay buffers) once; a file that
        fails raises `CheckpointError` naming it and the epochs to roll back to.

        Args:
            epoch: a committed epoch.
        """
        directory = self.epoch_dir(epoch)
        files = sorted(directory.glob("*.zip")) + sorted(directory.glob(f"*{BUFFER_SUFFIX}"))
        if not files:
            self._unreadable(epoch, directory / POLICY_FILE, "it is missing")
        for path in files:
            try:
                if path.suffix == ".zip":
                    with zipfile.ZipFile(path) as archive:
                        bad = archive.testzip()
                    if bad is not None:
                        raise ValueError(f"member {bad} is corrupt")
                else:
                    with path.open("rb") as handle:
                        pickle.load(handle)
            except Exception as error:
                self._unreadable(epoch, path, f"{type(error).__name__}: {error}")

    def _unreadable(self, epoch: int, path: Path, why: str) -> None:
        earlier = [e for e in self.reachable_epochs() if e < epoch]
        if earlier:
            hint = f"roll back with `gcurriculum resume {self.root} --from-epoch {earlier[-1]}`"
        else:
            hint = "no earlier epoch keeps its replay buffer: start the run again"
        raise CheckpointError(f"{path}: committed epoch {epoch} cannot be read ({why}); {hint}")

    def rollback(self, epoch: int) -> RunManifest:
        """Forget the epochs after ``epoch`` so that training continues from its checkpoint.

        Raises `RollbackError` (naming what is possible) when ``epoch`` is not committed or its
        replay buffer was pruned.

        Args:
            epoch: the committed epoch to continue from (0: the untrained agent).
        """
        manifest = self.read_manifest()
        committed = [0, *(r.epoch for r in manifest.epochs)]
        reachable = self.reachable_epochs()
        if epoch not in committed:
            raise RollbackError(
                f"from_epoch: epoch {epoch} is not committed in {self.root}; it can roll back "
                f"to epoch {', '.join(map(str, reachable))}"
            )
        if epoch not in reachable:
            raise RollbackError(
                f"from_epoch: epoch {epoch}'s replay buffer was pruned; {self.root} can roll "
                f"back to epoch {', '.join(map(str, reachable))} (the newest {KEPT_BUFFERS} "
                "committed epochs keep theirs)"
            )
        manifest.epochs = [r for r in manifest.epochs if r.epoch <= epoch]
        manifest.final_test = None
        manifest.registered_model = None
        self.write_manifest(manifest)
        return manifest
