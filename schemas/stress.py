"""The record of a stress test (``gcurriculum stress``, `gc_lib.ga.stress`): a frozen
policy's failing scenarios searched for by the GA and by random draws within an
environment-step budget, seed by seed; written as ``stress.json`` beside the failing
scenarios."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

from schemas.benchmark import BenchmarkId


class _Record(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class StressSearch(_Record):
    """One searcher's search on one seed."""

    searcher: str = Field(description="ga (bred populations) or random (fresh draws).")
    seed: int = Field(ge=0)
    env_steps: int = Field(ge=0)
    episodes: int = Field(ge=0)
    iterations: int = Field(ge=0)
    failures: int = Field(ge=0, description="Distinct realised scenarios the policy failed.")
    lineages: int = Field(
        ge=0,
        description="The failures' distinct seeds: one per founding failure, as bred "
        "scenarios keep a failing parent's seed (random search: one per failure).",
    )
    mean_distance: float | None = Field(
        ge=0,
        description="Mean genetic distance between two of the failures (edit distance of "
        "realised scenarios); None for fewer than two.",
    )
    failures_file: str = Field(description="The failing scenarios (a curriculum file), relative.")

    @property
    def per_1000_steps(self) -> float:
        return 1000 * self.failures / self.env_steps if self.env_steps else 0.0

    @property
    def lineages_per_1000_steps(self) -> float:
        return 1000 * self.lineages / self.env_steps if self.env_steps else 0.0


class StressReport(_Record):
    """A whole stress test: what was tested, how, and each search."""

    benchmark: BenchmarkId
    source: str = Field(description="The policy: a checkpoint path or a registered model URI.")
    env_step_budget: int = Field(ge=1, description="Per searcher and seed.")
    population_size: int = Field(ge=1)
    seeds: list[int] = Field(min_length=1)
    searches: list[StressSearch]
    host: str = Field(description="CPU model of the machine that ran it.")
