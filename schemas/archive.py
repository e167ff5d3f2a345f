"""The failure archive of a benchmark: every failing scenario any committed epoch found.

It is the regression suite of re-training: a challenger must not fail scenarios the champion
passes. Entries are realised scenarios (one gene per draw), deduplicated by (seed, genes) — the
seed also fixes the episode's per-step noise — and capped at ``cap`` entries, the newest kept.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from schemas.benchmark import BenchmarkId
from schemas.genome import Curriculum, Genome

DEFAULT_ARCHIVE_CAP = 5000
"""Entries kept per benchmark: 5000 LunarLander scenarios replay in about a minute on a core."""


class ArchiveEntry(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    scenario: Genome = Field(description="The realised scenario.")
    source: str = Field(description="The run directory (or MLflow run) that found it.")
    epoch: int = Field(ge=0, description="The committed epoch that found it.")
    kind: Literal["curriculum", "test"] = Field(
        description="Found by the epoch's search (a curriculum scenario) or failed in its test."
    )

    @property
    def key(self) -> tuple[int, tuple[float, ...]]:
        return (self.scenario.seed, self.scenario.genes)


class FailureArchive(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    benchmark: BenchmarkId
    version: int = Field(0, ge=0, description="Incremented by every update that adds entries.")
    cap: int = Field(DEFAULT_ARCHIVE_CAP, ge=1, description="Most entries kept (newest).")
    entries: list[ArchiveEntry] = Field(default_factory=list, description="Oldest first.")

    def add(self, new: list[ArchiveEntry]) -> FailureArchive:
        """A new version with the entries not already archived, capped; self if none."""
        seen = {e.key for e in self.entries}
        fresh = []
        for entry in new:
            if entry.scenario.benchmark != self.benchmark:
                raise ValueError(
                    f"an entry of {entry.scenario.benchmark!r} in the {self.benchmark!r} archive"
                )
            if entry.key not in seen:
                seen.add(entry.key)
                fresh.append(entry)
        if not fresh:
            return self
        entries = (self.entries + fresh)[-self.cap :]
        return self.model_copy(update={"version": self.version + 1, "entries": entries})

    @property
    def scenarios(self) -> list[Genome]:
        return [e.scenario for e in self.entries]

    def as_curriculum(self) -> Curriculum:
        """The archive in curriculum form, so `gcurriculum replay FILE --index i` plays it."""
        return Curriculum(
            benchmark=self.benchmark,
            epoch=0,
            method="failure-archive",
            genomes=self.scenarios,
            realised=self.scenarios,
        )
