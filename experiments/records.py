"""Run records pooled into a comparison's tables: a published table is rebuilt from records
the repository keeps, and a record that does not belong is refused.

A *record* is a run directory, or what is kept of one (``manifest.json``, and optionally its
per-epoch table, curricula and test set): `RunStore` reads both alike. `pool_records` matches
the records of a directory to the runs a comparison spec describes (`expected`: one config per
row label and seed) and refuses, naming the record and the field, one whose config is not the
spec's for its row, a row and seed recorded twice, or a record no row expects; a spec run
with no record, or one whose run has not finished, is listed (and refused unless a partial
table is asked for); an unfinished run can be tabulated with the epochs it has, and
`PooledRecords.gaps_note` then says in the tables which runs are left out or unfinished.
`keep_records` copies the small files of the pooled runs into a folder of the repository,
where a record further along than the run it would be copied from stays as it is (the run
was restarted on another machine and has not caught up).
"""

from __future__ import annotations

import shutil
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from gc_lib.results.reporting import epochs_markdown
from gc_lib.results.run_store import RunDirError, RunStore
from gc_lib.rl.actor_file import save_actor
from gc_lib.rl.agents import load_agent
from schemas.config import RunConfig
from schemas.results import RunSummary

RunKey = tuple[str, int]
"""(row label, seed)."""


class RecordError(ValueError):
    """A record that cannot be pooled (one line, naming the record and the field)."""


@dataclass
class PooledRecords:
    runs: list[RunSummary] = field(default_factory=list)
    """Finished runs, in the spec's order."""
    missing: list[RunKey] = field(default_factory=list)
    """Spec runs with no record."""
    unfinished: list[RunKey] = field(default_factory=list)
    """Spec runs whose record has not reached its last epoch and final test."""
    in_progress: list[RunSummary] = field(default_factory=list)
    """The unfinished runs that have committed an epoch, in the spec's order."""
    planned_epochs: dict[RunKey, int] = field(default_factory=dict)
    """Each spec run's epochs, in the spec's order."""

    def complete(self) -> bool:
        return not self.missing and not self.unfinished

    def tabulated(self, *, unfinished: bool = False) -> list[RunSummary]:
        """The finished runs, and with ``unfinished`` the unfinished ones that have an epoch,
        in the spec's order."""
        runs = [*self.runs, *(self.in_progress if unfinished else ())]
        rank = {key: i for i, key in enumerate(self.planned_epochs)}
        return sorted(runs, key=lambda r: rank[(r.label, r.seed)])

    def gaps(self, *, unfinished: bool = False) -> list[str]:
        """The spec's runs a table of `tabulated` leaves out, each with why."""
        shown = {(r.label, r.seed) for r in self.in_progress} if unfinished else set()
        out = [f"{label} seed {seed} (no record)" for label, seed in self.missing]
        for label, seed in self.unfinished:
            if (label, seed) not in shown:
                out.append(f"{label} seed {seed} (not finished)")
        return out

    def gaps_note(self, *, unfinished: bool = False) -> str:
        """What a table of `tabulated` is short of, for a reader (empty when complete)."""
        parts = []
        if unfinished and self.in_progress:
            runs = ", ".join(
                f"{r.label} seed {r.seed} ({len(r.epochs)} of "
                f"{self.planned_epochs[(r.label, r.seed)]} epochs)"
                for r in self.in_progress
            )
            parts.append(
                f"Unfinished runs, tabulated with the epochs they have: {runs}. Their *final* "
                "is their last epoch's policy and *selected* their validation-selected epoch so "
                "far, on the per-epoch test set, not the final test set."
            )
        gaps = self.gaps(unfinished=unfinished)
        if gaps:
            parts.append(f"Left out: {', '.join(gaps)}.")
        return f"**Partial tables.** {' '.join(parts)}\n" if parts else ""


def config_difference(recorded: RunConfig, expected: RunConfig) -> str | None:
    """The first field in which two configs differ, as ``field: 'a' (the spec: 'b')``."""
    mine, theirs = recorded.flat_params(), expected.flat_params()
    for key in sorted(mine.keys() | theirs.keys()):
        if mine.get(key) != theirs.get(key):
            return f"{key} is {mine.get(key)!r} (the spec: {theirs.get(key)!r})"
    return None


def _finished(summary: RunSummary, config: RunConfig) -> bool:
    done = bool(summary.epochs) and summary.epochs[-1].epoch == config.epochs
    return done and (summary.final_test is not None or not config.final_test_set_size)


def pool_records(
    expected: Mapping[RunKey, RunConfig], directories: Iterable[Path]
) -> PooledRecords:
    """The records among ``directories`` (each a run directory or a record) matched to the
    expected runs; `RecordError` for a record that does not belong (see the module)."""
    found: dict[RunKey, tuple[Path, RunSummary]] = {}
    for directory in sorted(directories):
        store = RunStore(directory)
        try:
            config = store.read_manifest().config
        except RunDirError as error:
            raise RecordError(f"records: {error}") from None
        key = (config.name, config.seed)
        if key not in expected:
            rows = ", ".join(sorted({label for label, _ in expected}))
            raise RecordError(
                f"records: {directory} is {key[0]} seed {key[1]}, which the spec does not "
                f"have (rows: {rows})"
            )
        if key in found:
            raise RecordError(
                f"records: {key[0]} seed {key[1]} is recorded twice ({found[key][0]} and "
                f"{directory})"
            )
        difference = config_difference(config, expected[key])
        if difference is not None:
            raise RecordError(f"records: {directory}: {difference}")
        found[key] = (directory, store.summary())
    pooled = PooledRecords(planned_epochs={key: c.epochs for key, c in expected.items()})
    for key, config in expected.items():
        if key not in found:
            pooled.missing.append(key)
        elif not _finished(found[key][1], config):
            pooled.unfinished.append(key)
            if found[key][1].epochs:
                pooled.in_progress.append(found[key][1])
        else:
            pooled.runs.append(found[key][1])
    return pooled


def check_pooled(runs: list[RunSummary]) -> list[str]:
    """The row labels of runs tabulated together, in order of appearance; `RecordError` for
    a row and seed given twice, no run with a committed epoch, or runs of several
    benchmarks."""
    seen: set[RunKey] = set()
    for run in runs:
        if (run.label, run.seed) in seen:
            raise RecordError(
                f"run_dirs: two runs of {run.label} with seed {run.seed}; name them apart "
                "with --labels"
            )
        seen.add((run.label, run.seed))
    if not runs:
        raise RecordError("run_dirs: none of these runs has a committed epoch yet")
    benchmarks = {r.benchmark for r in runs}
    if len(benchmarks) > 1:
        raise RecordError(f"run_dirs: runs of several benchmarks ({', '.join(sorted(benchmarks))})")
    return list(dict.fromkeys(r.label for r in runs))


def _progress(store: RunStore) -> tuple[int, bool]:
    """How far a record is: its epochs, and whether its final test is done."""
    manifest = store.read_manifest()
    return len(manifest.epochs), manifest.final_test is not None


def keep_records(runs: Iterable[RunSummary], target: Path, *, curricula: bool = False) -> list[str]:
    """Copy each run's manifest, its per-epoch table (``epochs.md``), test set, which test
    scenarios each epoch's policy failed (``epochs/NNNN/test_failures.json``, a list of
    indices), its curricula's retests where `gcurriculum retest` made them, and with
    ``curricula`` its curricula (realised scenarios), into ``target/<run dir name>/``. The
    epochs kept are those of the manifest as copied (a running run may have committed another
    epoch since it was pooled), every file of them present. A record already kept replaces
    what is there whole, unless the kept one is further along (more epochs, or as many and
    its final test done): a run restarted from scratch, its directory lost with a machine,
    does not roll back the record of its first execution. A record that already is the kept
    one (``target`` the folder it was pooled from, or a link to it: ``--records`` pooling the
    kept records beside new run directories through a folder of links) stays as it is, never
    removed to be copied onto itself. Returns the names of the records left as they were,
    each with the epochs kept and the run's."""
    paths = [
        RunStore.test_failures_path,
        RunStore.curriculum_retest_path,
        *([RunStore.curriculum_path] if curricula else []),
    ]
    behind = []
    for run in runs:
        store = RunStore(run.run_dir)
        kept = RunStore(target / Path(run.run_dir).name)
        if kept.root.exists() and kept.root.resolve() == store.root.resolve():
            continue
        if kept.manifest_path.exists():
            kept_at, run_at = _progress(kept), _progress(store)
            if kept_at > run_at:
                behind.append(
                    f"{kept.root.name} (kept: {kept_at[0]} epochs, {run.run_dir}: {run_at[0]})"
                )
                continue
        if kept.root.exists():
            shutil.rmtree(kept.root)
        kept.root.mkdir(parents=True)
        shutil.copyfile(store.manifest_path, kept.manifest_path)
        epochs = kept.read_manifest().epochs
        if store.test_set_path.exists():
            shutil.copyfile(store.test_set_path, kept.test_set_path)
        kept.epochs_table_path.write_text(epochs_markdown(epochs))
        for record in epochs:
            for path in paths:
                source = path(store, record.epoch)
                if source.exists():
                    path(kept, record.epoch).parent.mkdir(parents=True, exist_ok=True)
                    shutil.copyfile(source, path(kept, record.epoch))
        keep_actors(store, kept)
    return behind


def keep_actors(store: RunStore, kept: RunStore) -> None:
    """The actors of the run's last and validation-selected epochs' policies, written into
    the record ``kept`` (`gc_lib.rl.actor_file`: a fraction of a checkpoint's size, playing
    exactly as it), where the run directory still holds those checkpoints.
    ``gcurriculum evaluate --checkpoint RECORD`` then scores the selected one, ``RECORD/epochs/
    NNNN`` either."""
    manifest = kept.read_manifest()
    if not manifest.epochs:
        return
    for epoch in sorted({manifest.last_epoch, manifest.selected_epoch}):
        if not store.policy_path(epoch).exists():
            continue  # a record pooled without its run directory: nothing to take
        model = load_agent(manifest.config.agent, store.epoch_dir(epoch))
        kept.epoch_dir(epoch).mkdir(parents=True, exist_ok=True)
        save_actor(model, manifest.config.agent, kept.actor_path(epoch))
