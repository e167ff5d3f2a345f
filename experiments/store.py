"""The comparison directory, owned: where each run of a grid lives, which folders are records,
and the files a comparison leaves for a person — as `gc_lib.results.run_store.RunStore` owns
one run directory.

A comparison directory (``gcurriculum compare --dir``, or the ``runs/`` folder of records kept
under docs/results) holds one run directory or record per row label and seed, named
``<label>-seed<seed>``, and the report ``results.md`` / ``curves.png`` / ``tsne.png``. An
*experiment folder* (docs/results/<name>/) holds its spec ``spec.toml``, the kept records in
``runs/`` (a comparison directory), and for paired re-training the start policies'
evaluations ``starts.jsonl``; a start is named ``runs/<experiment>/<run>/epochs/<N>``. No other
module spells these names.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path

from experiments.records import PooledRecords, RunKey, keep_records, pool_records
from gc_lib.results.run_store import RunStore
from schemas.config import RunConfig
from schemas.results import RunSummary

SPEC_FILE = "spec.toml"
STARTS_FILE = "starts.jsonl"
RECORDS_DIR = "runs"
RESULTS_FILE = "results.md"
CURVES_FILE = "curves.png"
TSNE_FILE = "tsne.png"
SEED_MARK = "-seed"


class ExperimentStore:
    """Paths, records and pooling of one comparison directory (or experiment folder)."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)

    @staticmethod
    def run_name(label: str, seed: int) -> str:
        """The folder name of a row's run for one seed."""
        return f"{label}{SEED_MARK}{seed}"

    def run_dir(self, label: str, seed: int) -> Path:
        """Where the comparison keeps the run of ``label`` with ``seed``."""
        return self.root / self.run_name(label, seed)

    def run_dir_of(self, config: RunConfig) -> Path:
        """Where the comparison keeps the run of ``config`` (its label and seed)."""
        return self.run_dir(config.name, config.seed)

    def record_dirs(self) -> list[Path]:
        """The run directories (or records) here: the folders holding a manifest, by name."""
        if not self.root.is_dir():
            return []
        return [d for d in sorted(self.root.iterdir()) if RunStore(d).manifest_path.exists()]

    def record(self, name: str) -> RunStore | None:
        """The record of the run folder ``name`` here (None: there is none)."""
        store = RunStore(self.root / name)
        return store if store.manifest_path.exists() else None

    def pool(self, expected: Mapping[RunKey, RunConfig]) -> PooledRecords:
        """The records here matched to the runs a spec expects
        (`experiments.records.pool_records`)."""
        return pool_records(expected, self.record_dirs())

    def keep(self, runs: Iterable[RunSummary], *, curricula: bool = False) -> list[str]:
        """Keep the small files of ``runs`` here, one record per run folder
        (`experiments.records.keep_records`); the names of records left as they were."""
        return keep_records(runs, self.root, curricula=curricula)

    @property
    def results_path(self) -> Path:
        return self.root / RESULTS_FILE

    @property
    def curves_path(self) -> Path:
        return self.root / CURVES_FILE

    @property
    def tsne_path(self) -> Path:
        return self.root / TSNE_FILE

    # an experiment folder: its spec, its kept records, its start policies' evaluations

    @property
    def spec_path(self) -> Path:
        return self.root / SPEC_FILE

    @property
    def starts_path(self) -> Path:
        return self.root / STARTS_FILE

    @property
    def records(self) -> ExperimentStore:
        """The comparison directory of the folder's kept records."""
        return ExperimentStore(self.root / RECORDS_DIR)

    @staticmethod
    def start_name(start: str) -> str:
        """A paired start's name: the run folder of the epoch it names (``runs/<experiment>/
        <run>/epochs/<N>``); ValueError for a start of another shape."""
        parts = Path(start).parts
        if len(parts) != 5 or parts[0] != RECORDS_DIR or not _is_epoch_path(Path(start)):
            raise ValueError(f"starts: {start!r} is not runs/<experiment>/<run>/epochs/<N>")
        return parts[2]


def _is_epoch_path(path: Path) -> bool:
    """``path`` names an epoch directory of a run folder (whether or not it exists here)."""
    epochs = RunStore(path.parent.parent).epoch_dir(0).parent
    return path.name.isdigit() and path.parent == epochs
