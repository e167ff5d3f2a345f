"""A run directory's MLflow identity: the MLflow run a directory logs to is the one made for it.

A run directory names its MLflow run (the manifest's ``mlflow_run_id``); the MLflow run names
the directory it was made for (its tag ``run_dir``, the resolved path). A directory that is
moved, copied or restored keeps the id, so before a resume or a rollback writes anything to
MLflow, `bind` compares the two:

- **the same directory**: nothing changes;
- **moved** (the directory the MLflow run was made for holds no run any more): the MLflow run
  follows the directory: its ``run_dir`` tag is the new place, ``moved_from`` the old one;
- **copied** (that directory still holds a run): the copy gets an MLflow run of its own,
  tagged ``copied_from`` (the original's run id and directory), holding the copy's committed
  epochs; the original's MLflow run is not touched, not even tagged;
- **unknown to this tracking store** (restored onto a machine whose store never saw it): a new
  MLflow run too, tagged ``restored_from`` with the old id.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from mlflow.exceptions import MlflowException

from gc_lib.results.run_store import RunDirError, RunStore
from schemas.results import RunManifest
from tasks import tracking

RUN_DIR_TAG = "run_dir"
"""The MLflow run's tag naming the directory it was made for (`tracking.start_run` sets it)."""


@dataclass(frozen=True)
class Binding:
    """What `bind` found and did: ``kind`` is ``same``, ``moved``, ``copied`` or ``restored``."""

    kind: str
    manifest: RunManifest
    previous_run_id: str

    def message(self, root: Path) -> str | None:
        """One line for the log (None: nothing changed)."""
        if self.kind == "same":
            return None
        if self.kind == "moved":
            return f"{root} was moved; MLflow run {self.previous_run_id} follows it"
        what = "a copy of another run directory" if self.kind == "copied" else "restored"
        return (
            f"{root} is {what}: it logs to a new MLflow run {self.manifest.mlflow_run_id} "
            f"({self.kind}_from {self.previous_run_id}, left as it was)"
        )


def _original_dir(run_id: str) -> tuple[bool, str | None]:
    """(whether this tracking store knows the run, the directory it was made for)."""
    try:
        run = tracking.client().get_run(run_id)
    except MlflowException as error:
        if error.error_code == "RESOURCE_DOES_NOT_EXIST":
            return False, None
        raise
    return True, run.data.tags.get(RUN_DIR_TAG)


def _holds_run(directory: Path) -> bool:
    store = RunStore(directory)
    try:
        return store.exists() and bool(store.read_manifest().mlflow_run_id)
    except RunDirError:  # a damaged manifest is still somebody's run
        return True


def bind(store: RunStore, manifest: RunManifest) -> Binding:
    """The MLflow run ``store``'s directory may write to, made its own first (see the module
    docstring); the manifest is rewritten when the run changes. Call before anything is
    logged for a resumed or rolled-back run."""
    here = store.root.resolve()
    previous = manifest.mlflow_run_id
    known, made_for = _original_dir(previous)
    if known and (made_for is None or Path(made_for) == here):
        if made_for is None:  # a run made before the tag: it is this directory's from now on
            tracking.client().set_tag(previous, RUN_DIR_TAG, str(here))
        return Binding("same", manifest, previous)
    if known and made_for is not None and not _holds_run(Path(made_for)):
        mlflow_client = tracking.client()
        mlflow_client.set_tag(previous, RUN_DIR_TAG, str(here))
        mlflow_client.set_tag(previous, "moved_from", made_for)
        return Binding("moved", manifest, previous)
    kind = "copied" if known else "restored"
    origin = f"{previous} ({made_for})" if known else previous
    run_id = tracking.start_run(manifest.config, here, manifest.code_versions, manifest.hosts)
    tracking.client().set_tag(run_id, f"{kind}_from", origin)
    manifest = manifest.model_copy(update={"mlflow_run_id": run_id, "registered_model": None})
    store.write_manifest(manifest)
    tracking.log_epochs_once(run_id, manifest.epochs, store)
    if manifest.final_test is not None:
        tracking.log_final_test(run_id, manifest.final_test)
    return Binding(kind, manifest, previous)
