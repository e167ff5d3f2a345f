"""Re-training with a promotion gate: its settings, the paired evaluations of champion and
challenger, what the gate can detect, the decision, and what a re-training did.

The gate is two tests, both of which the challenger must pass (`gc_lib.results.promotion`):

- **held-out test**: on a fresh set of scenarios (its own seed stream, never used for training,
  validation or another gate), the challenger fails significantly less than the champion
  (exact one-sided McNemar, ``alpha``), and its mean reward is at most ``reward_margin`` ×
  |the champion's| below the champion's;
- **not worse on the failure archive**: on the scenarios earlier runs failed, the challenger is
  shown to fail at most ``archive_margin`` more of them than the champion (a non-inferiority
  test of the paired difference, Tango's score test, ``archive_alpha``). The scenarios the
  champion's own policy failed in its run's test are left out (the champion fails every one of
  them by construction, the challenger fewer by chance alone), as are the challenger's; with
  fewer than ``archive_min_size`` scenarios left the test only warns. The archive is hard by
  construction, so it can veto but never promote.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from schemas.archive import DEFAULT_ARCHIVE_CAP
from schemas.benchmark import BenchmarkId
from schemas.config import MethodId


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class GateConfig(_Model):
    """When a challenger replaces the champion."""

    alpha: float = Field(
        0.05,
        gt=0,
        lt=1,
        description="Held-out test: significance level of the one-sided exact McNemar test "
        "that the challenger fails less.",
    )
    archive_alpha: float = Field(
        0.05,
        gt=0,
        lt=1,
        description="Failure archive: significance level of the non-inferiority test; the "
        "challenger must be shown not worse than the champion by more than archive_margin.",
    )
    archive_margin: float = Field(
        0.05,
        gt=0,
        lt=1,
        description="Failure archive: the most the challenger's failure rate on the archive may "
        "exceed the champion's (0.05: five percentage points).",
    )
    archive_min_size: int = Field(
        100,
        ge=1,
        description="Failure archive: with fewer scenarios (after leaving out the two policies' "
        "own test failures) the archive test only warns, it cannot veto.",
    )
    reward_margin: float = Field(
        0.05,
        ge=0,
        description="The challenger's mean reward on the held-out test may be at most this "
        "fraction of |the champion's| below the champion's.",
    )
    test_size: int = Field(
        1000, ge=1, description="Fresh held-out scenarios of the gate (unless detectable_drop)."
    )
    detectable_drop: float | None = Field(
        None,
        gt=0,
        lt=1,
        description="Size the held-out test to detect this drop in failure rate (e.g. 0.02: "
        "two percentage points) with `power`, at the champion's failure rate; None: use "
        "test_size.",
    )
    power: float = Field(0.8, gt=0, lt=1, description="Power the gate is sized or judged at.")
    max_test_size: int = Field(20000, ge=1, description="The most scenarios a sized gate may play.")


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


class GateTest(_Model):
    """One of the gate's two tests."""

    name: Literal["held-out test", "failure archive"]
    paired: PairedEvaluation
    p_value: float = Field(ge=0, le=1)
    alpha: float
    passed: bool
    reason: str
    binding: bool = Field(
        True,
        description="False: too few scenarios (archive_min_size) for the test to veto; it "
        "passed, and its reason says whether it would have.",
    )


class PowerStatement(_Model):
    """What the held-out test can see, stated before the challenger trains."""

    champion_failure_rate: float | None = Field(
        description="The champion's failure rate the statement assumes (its recorded test)."
    )
    scenarios: int = Field(ge=1, description="Held-out scenarios the gate plays.")
    alpha: float
    power: float
    detectable_drop: float | None = Field(
        description="The smallest drop in failure rate detected with `power` (None: none can "
        "be, e.g. a champion that never fails)."
    )
    archive_scenarios: int | None = Field(
        None, ge=0, description="Archive scenarios the gate will play (None: not stated)."
    )
    archive_power: float | None = Field(
        None,
        ge=0,
        le=1,
        description="Probability that the archive test finds a challenger exactly as good as "
        "the champion not worse, at least (the two failing independently, at the failure rate "
        "that makes it smallest); None: no binding archive test.",
    )
    assumption: str = (
        "exact one-sided McNemar; the two policies' failures independent given their rates "
        "(policies that fail on the same scenarios, the usual case, give fewer discordant "
        "pairs and more power, so the drop is an upper bound)"
    )

    def sentence(self) -> str:
        if self.detectable_drop is None:
            held_out = (
                f"the gate's {self.scenarios} held-out scenarios can detect no drop in failure "
                f"rate (champion's: {_pct(self.champion_failure_rate)})"
            )
        else:
            held_out = (
                f"with {self.scenarios} held-out scenarios the gate detects a drop of "
                f"{100 * self.detectable_drop:.1f} percentage points or more from the "
                f"champion's {_pct(self.champion_failure_rate)} with {100 * self.power:.0f} % "
                f"power (α = {self.alpha})"
            )
        if self.archive_scenarios is None:
            return held_out
        if self.archive_power is None:
            return (
                f"{held_out}; the archive's {self.archive_scenarios} scenarios are too few to "
                "veto (it can only warn)"
            )
        return (
            f"{held_out}; on the archive's {self.archive_scenarios} scenarios a challenger as "
            f"good as the champion is found not worse with at least "
            f"{100 * self.archive_power:.0f} % power"
        )


def _pct(rate: float | None) -> str:
    return "unknown failure rate" if rate is None else f"{100 * rate:.1f} %"


Verdict = Literal["promoted", "rejected", "stale"]


class GateDecision(_Model):
    """What the gate decided, and why; ``stale`` when the champion it faced was no longer the
    champion by the time it would have promoted (a manual move in between)."""

    verdict: Verdict
    reason: str
    champion: str = Field(description="models:/ URI of the champion the gate faced.")
    challenger: str = Field(description="models:/ URI of the challenger.")
    test: GateTest
    archive: GateTest | None = Field(
        description="None: the archive held no scenario but the two policies' own."
    )
    archive_left_out: int = Field(
        0,
        ge=0,
        description="Archive scenarios not played: the test failures of the champion's and "
        "the challenger's own policies.",
    )
    reward_ok: bool
    stream: int = Field(ge=0, description="The held-out test's seed stream (the gate number).")
    archive_version: int = Field(ge=0, description="The archive version the gate played.")
    power: PowerStatement
    gate: GateConfig

    @property
    def promote(self) -> bool:
        return self.verdict == "promoted"

    @model_validator(mode="after")
    def _consistent(self) -> GateDecision:
        passes = (
            self.test.passed and self.reward_ok and (self.archive is None or self.archive.passed)
        )
        if self.verdict == "promoted" and not passes:
            raise ValueError("a promoted challenger must pass both tests and the reward margin")
        return self

    def markdown(self) -> str:
        """The decision as a person reads it (a Prefect artifact, the CLI)."""
        verdict = {
            "promoted": "**promoted**",
            "rejected": "**rejected** (the champion stays)",
            "stale": "**not promoted: stale** (the champion changed while it trained)",
        }[self.verdict]
        lines = [
            f"# Challenger {self.challenger}: {verdict}\n",
            f"{self.reason}.\n",
            "| test | scenarios | champion fails | challenger fails | only champion "
            "| only challenger | p | α | passed |",
            "|---|---:|---:|---:|---:|---:|---:|---:|---|",
        ]
        for test in (self.test, self.archive):
            if test is None:
                continue
            p = test.paired
            lines.append(
                f"| {test.name} | {p.scenarios} | {100 * p.champion_failure_rate:.2f} % "
                f"| {100 * p.challenger_failure_rate:.2f} % | {p.only_champion_fails} "
                f"| {p.only_challenger_fails} | {test.p_value:.4g} | {test.alpha} "
                f"| {'yes' if test.passed else 'no'} |"
            )
        p = self.test.paired
        lines += [
            "",
            f"Mean reward on the held-out test: champion {p.champion_reward:.2f}, challenger "
            f"{p.challenger_reward:.2f} (margin {100 * self.gate.reward_margin:.0f} %: "
            f"{'kept' if self.reward_ok else 'exceeded'}). Held-out seed stream {self.stream}; "
            f"failure archive version {self.archive_version}, margin "
            f"{100 * self.gate.archive_margin:g} points, {self.archive_left_out} of its "
            "scenarios left out (the two policies' own test failures)"
            + ("" if self.archive is None or self.archive.binding else "; it could only warn")
            + f". Before it trained: {self.power.sentence()}.",
        ]
        return "\n".join(lines) + "\n"


ChampionAction = Literal["bootstrap", "gate", "manual-promote", "rollback"]


class ChampionMove(_Model):
    """One entry of a registered model's champion history (the audit log of its alias)."""

    action: ChampionAction
    champion_before: str | None
    champion_after: str | None = Field(description="None: the move did not happen (stale).")
    who: str = Field(description="user@host that made the move.")
    when: str = Field(description="ISO time of the move.")
    reason: str = Field("", description="Why: a gate's reason, or the --reason of a hand move.")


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
    archive_versions: int = Field(
        20, ge=1, description="Archive versions kept in MLflow (older ones are deleted)."
    )
    runs_root: str = Field("runs", description="Where the challenger's run directory goes.")


class RetrainResult(_Model):
    """What a re-training did."""

    challenger: str = Field(description="models:/ URI of the new version.")
    champion_before: str = Field(description="models:/ URI of the champion it faced.")
    champion_after: str = Field(description="models:/ URI of the champion now.")
    bootstrapped: bool = Field(
        False, description="The champion it faced was made from the best registered version."
    )
    decision: GateDecision
    archive_version_used: int = Field(ge=0, description="Archive version the gate played.")
    archive_version: int = Field(ge=0, description="Archive version after adding its failures.")
    run_dir: str
