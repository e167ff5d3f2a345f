"""Re-training with a promotion gate: its settings, a paired evaluation of champion and
challenger, the decision, and what a re-training did."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from schemas.archive import DEFAULT_ARCHIVE_CAP
from schemas.benchmark import BenchmarkId
from schemas.config import MethodId


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class GateConfig(_Model):
    """When a challenger replaces the champion."""

    alpha: float = Field(
        0.05, gt=0, lt=1, description="Significance level of the one-sided exact McNemar test."
    )
    reward_tolerance: float = Field(
        0.05,
        ge=0,
        description="The challenger's mean reward may be at most this fraction of |the "
        "champion's| below the champion's.",
    )


class PairedEvaluation(_Model):
    """Both policies on the same scenarios."""

    scenarios: int = Field(ge=1)
    champion_failures: int = Field(ge=0)
    challenger_failures: int = Field(ge=0)
    only_challenger_fails: int = Field(ge=0, description="Discordant: counts against it.")
    only_champion_fails: int = Field(ge=0, description="Discordant: counts for it.")
    champion_reward: float
    challenger_reward: float

    @property
    def champion_failure_rate(self) -> float:
        return self.champion_failures / self.scenarios

    @property
    def challenger_failure_rate(self) -> float:
        return self.challenger_failures / self.scenarios


class GateDecision(_Model):
    promote: bool
    p_value: float = Field(ge=0, le=1)
    reason: str
    paired: PairedEvaluation
    gate: GateConfig

    def markdown(self, champion: str, challenger: str) -> str:
        """The decision as a person reads it (a Prefect artifact)."""
        p = self.paired
        verdict = "**promoted**" if self.promote else "**rejected** (the champion stays)"
        return (
            f"# Challenger {challenger}: {verdict}\n\n"
            f"The challenger {self.reason}.\n\n"
            f"| | champion {champion} | challenger {challenger} |\n|---|---:|---:|\n"
            f"| failure rate | {100 * p.champion_failure_rate:.2f} % "
            f"| {100 * p.challenger_failure_rate:.2f} % |\n"
            f"| mean reward | {p.champion_reward:.2f} | {p.challenger_reward:.2f} |\n\n"
            f"{p.scenarios} paired scenarios; only the champion fails {p.only_champion_fails}, "
            f"only the challenger fails {p.only_challenger_fails}; exact McNemar p = "
            f"{self.p_value:.4g} (α = {self.gate.alpha}), reward tolerance "
            f"{100 * self.gate.reward_tolerance:.0f} %.\n"
        )


class RetrainConfig(_Model):
    """One re-training: warm-start from the champion, train more epochs, gate the result."""

    benchmark: BenchmarkId = Field(description="Benchmark to re-train on.")
    method: MethodId = Field("gc", description="Training method of the challenger.")
    preset: str = Field("demo", description="Preset the challenger's config starts from.")
    epochs: int = Field(
        2, ge=1, description="K: epochs the challenger trains on top of the champion."
    )
    overrides: dict[str, Any] = Field(
        default_factory=dict, description="Dotted config overrides of the challenger's run."
    )
    gate: GateConfig = Field(default_factory=GateConfig)
    archive_cap: int = Field(DEFAULT_ARCHIVE_CAP, ge=1, description="Failure archive size cap.")
    runs_root: str = Field("runs", description="Where the challenger's run directory goes.")


class RetrainResult(_Model):
    """What a re-training did."""

    challenger: str = Field(description="models:/ URI of the new version.")
    champion_before: str | None = Field(description="models:/ URI of the champion it faced.")
    champion_after: str = Field(description="models:/ URI of the champion now.")
    decision: GateDecision | None = Field(description="None: there was no champion yet.")
    archive_version_used: int = Field(ge=0, description="Archive version the gate played.")
    archive_version: int = Field(ge=0, description="Archive version after adding its failures.")
    run_dir: str
