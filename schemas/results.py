"""Results written to disk and returned by pipeline stages: evaluation, GA and training stats,
the per-epoch record and the run manifest that makes interrupted runs resumable. (One module
for all of them: they nest in each other and in the manifest file they make up.)"""

from __future__ import annotations

from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, model_validator

from schemas import metrics as M
from schemas.config import RunConfig


class _Record(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class EvaluationResult(_Record):
    """A policy on a set of scenarios: failure rate and reward, each with its standard error."""

    episodes: int = Field(ge=1)
    failures: int = Field(ge=0)
    failure_rate: float = Field(ge=0, le=1)
    failure_rate_stderr: float = Field(ge=0, description="sqrt(p (1 - p) / n).")
    failure_rate_ci_low: float = Field(ge=0, le=1, description="Wilson 95% interval, low end.")
    failure_rate_ci_high: float = Field(ge=0, le=1, description="Wilson 95% interval, high end.")
    mean_reward: float
    reward_stderr: float = Field(ge=0, description="Sample std (ddof=1) / sqrt(n).")
    mean_episode_length: float = Field(ge=0)
    outcomes: dict[str, int] = Field(description="Episode count per outcome (landed, crashed...).")
    env_steps: int = Field(ge=0)


class SearchStats(_Record):
    """What one epoch's curriculum generation did."""

    iterations: int = Field(ge=0)
    episodes: int = Field(ge=0)
    env_steps: int = Field(ge=0)
    failures_found: int = Field(ge=0)
    curriculum_size: int = Field(ge=0)
    population_failure_rates: list[float] = Field(description="Failure rate of each iteration.")
    mean_genome_length: float = Field(ge=0, description="Of the curriculum genomes, as bred.")
    mean_realised_length: float = Field(
        0.0, ge=0, description="Of the curriculum's realised scenarios (draws per scenario)."
    )
    fallback_share: float = Field(
        0.0,
        ge=0,
        le=1,
        description="Share of curriculum scenarios with at least one draw from the seed's "
        "fallback stream (on LunarLander that always includes the failure's severity).",
    )
    mean_fallback_draws: float = Field(
        0.0, ge=0, description="Mean number of fallback draws per curriculum scenario."
    )
    curriculum_genetic_distance: float = Field(
        ge=0,
        description="Mean Levenshtein distance between consecutive realised curriculum "
        "scenarios, in generation order.",
    )
    curriculum_lineages: int | None = Field(
        None,
        ge=0,
        description="The curriculum genomes' distinct seeds: a bred scenario keeps a failing "
        "parent's seed, so this counts the founding failures (random draws that failed) the "
        "curriculum descends from; a curriculum of random draws has one per scenario. None in "
        "records made before it was counted.",
    )
    bred_share: float = Field(
        0.0,
        ge=0,
        le=1,
        description="Share of the curriculum found in populations the GA bred (crossover or "
        "mutation of earlier failures), not in the first, random population or a fresh random "
        "one: the number that says whether breeding shaped the curriculum. 0 without a GA.",
    )
    seconds: float = Field(ge=0)
    started_at_seconds: float | None = Field(
        None, ge=0, description="When the search began (Unix time; None in older records)."
    )
    extra: dict[str, float] = Field(
        default_factory=dict,
        description="Method-specific search metrics (logged as search_<key>), e.g. SPDL's KL.",
    )


class TrainStats(_Record):
    """What one epoch of training did."""

    steps: int = Field(ge=0)
    episodes: int = Field(ge=0)
    failures: int = Field(ge=0)
    mean_reward: float | None
    mean_genetic_distance: float = Field(
        ge=0,
        description="Mean distance between the realised scenarios of consecutive training "
        "episodes (the paper's, measured as each new example is loaded).",
    )
    curriculum_coverage: float | None = Field(
        None,
        ge=0,
        le=1,
        description="Share of the curriculum's scenarios played (at least one step) in "
        "training; None without a curriculum.",
    )
    random_episodes: int = Field(
        0, ge=0, description="Training episodes that played a fresh random scenario."
    )
    total_steps: int = Field(
        ge=0, description="The trained policy's own training steps since the start of the run."
    )
    adversary_steps: int = Field(0, ge=0, description="Adversary training steps this epoch.")
    seconds: float = Field(ge=0)
    cpu_seconds: float | None = Field(
        None,
        ge=0,
        description="CPU time the training process used meanwhile, all its threads (None in "
        "older records): about ``seconds`` on a core of its own, well below it when another "
        "process shared the core, above it when XLA computed on more than one.",
    )


class CurriculumRetest(_Record):
    """An epoch's curriculum replayed by the policy it was searched against (the epoch
    before's) and by the policy trained on it (the epoch's own): which of its scenarios each
    fails, and which of them training played. Indices are into the curriculum."""

    epoch: int = Field(ge=1, description="The epoch whose curriculum this is.")
    scenarios: int = Field(ge=1, description="Size of the curriculum.")
    order: list[int] = Field(
        description="The curriculum's indices in the order training meets them (its "
        "consumption rule's order)."
    )
    played: int = Field(
        ge=0,
        description="How many of them, from the first in that order, a training episode "
        "started on (the rest training never met).",
    )
    failed_before: list[int] = Field(description="Failed by the epoch before's policy.")
    failed_after: list[int] = Field(description="Failed by the epoch's policy, trained on it.")

    @property
    def failed_again(self) -> float | None:
        """Of the frozen policy's failures in the curriculum, the share the trained policy
        fails too (None: the frozen policy failed none)."""
        before = set(self.failed_before)
        return len(before.intersection(self.failed_after)) / len(before) if before else None

    @model_validator(mode="after")
    def _indices(self) -> CurriculumRetest:
        if sorted(self.order) != list(range(self.scenarios)):
            raise ValueError(f"order: not a permutation of the {self.scenarios} scenarios")
        if self.played > self.scenarios:
            raise ValueError(f"played: {self.played} of {self.scenarios} scenarios")
        for name in ("failed_before", "failed_after"):
            indices = getattr(self, name)
            if len(set(indices)) != len(indices) or not set(indices) <= set(self.order):
                raise ValueError(f"{name}: indices repeated or outside the curriculum")
        return self


class EpochRecord(_Record):
    """Everything one completed epoch produced; committed only once all of it is on disk."""

    epoch: int = Field(ge=1)
    ga: SearchStats
    train: TrainStats
    evaluation: EvaluationResult
    validation: EvaluationResult | None = Field(
        None, description="The epoch's policy on the validation set (None: no validation set)."
    )
    eval_seconds: float = Field(
        ge=0,
        description="Seconds the evaluation took to play and commit; where a lone run split it "
        "over its processes (the last epoch), the parts' seconds added up.",
    )
    wall_seconds: float | None = Field(
        None,
        ge=0,
        description="Wall-clock time from the previous epoch's commit (or this epoch's search, "
        "whichever came later) to this commit (None in older records): the search, training "
        "and evaluation seconds together where they ran one after the other, less where the "
        "epoch before's evaluation ran beside this epoch's search and training.",
    )
    committed_at_seconds: float | None = Field(
        None, ge=0, description="When the epoch was committed (Unix time; None in older records)."
    )
    env_steps_total: int = Field(ge=0, description="Training + GA env steps since the start.")
    curriculum_failed_again: float | None = Field(
        None,
        ge=0,
        le=1,
        description="Of the curriculum scenarios the frozen policy (the epoch before's) fails, "
        "the share the epoch's policy fails too (`CurriculumRetest.failed_again`); None "
        "without a GA curriculum or a failure in it.",
    )

    def metrics(self) -> dict[str, float]:
        """The per-epoch MLflow metrics (logged with ``step=epoch``), named as
        `schemas.metrics` says."""
        ev, ga, train = self.evaluation, self.ga, self.train
        out = {
            M.FAILURE_RATE: ev.failure_rate,
            M.REWARD: ev.mean_reward,
            M.FAILURE_RATE_STDERR: ev.failure_rate_stderr,
            M.REWARD_STDERR: ev.reward_stderr,
            M.EPISODE_LENGTH: ev.mean_episode_length,
            M.CURRICULUM_SIZE: float(ga.curriculum_size),
            M.BRED_SHARE: ga.bred_share,
            M.CURRICULUM_DISTANCE: ga.curriculum_genetic_distance,
            **(
                {M.CURRICULUM_LINEAGES: float(ga.curriculum_lineages)}
                if ga.curriculum_lineages is not None
                else {}
            ),
            M.ITERATIONS: float(ga.iterations),
            M.SEARCH_EPISODES: float(ga.episodes),
            M.SEARCH_ENV_STEPS: float(ga.env_steps),
            M.GENOME_LENGTH: ga.mean_genome_length,
            M.REALISED_LENGTH: ga.mean_realised_length,
            M.FALLBACK_SHARE: ga.fallback_share,
            M.FALLBACK_DRAWS: ga.mean_fallback_draws,
            **{f"{M.SEARCH_PREFIX}{key}": value for key, value in ga.extra.items()},
            M.SEARCH_SECONDS: ga.seconds,
            M.TRAIN_SECONDS: train.seconds,
            M.EVAL_SECONDS: self.eval_seconds,
            M.EPOCH_SECONDS: ga.seconds + train.seconds + self.eval_seconds,
            **({} if self.wall_seconds is None else {M.WALL_SECONDS: self.wall_seconds}),
            M.TRAIN_EPISODES: float(train.episodes),
            M.TRAIN_FAILURE_RATE: train.failures / train.episodes if train.episodes else 0.0,
            M.TRAIN_DISTANCE: train.mean_genetic_distance,
            M.TRAIN_STEPS_TOTAL: float(train.total_steps),
            M.ENV_STEPS_TOTAL: float(self.env_steps_total),
        }
        if train.curriculum_coverage is not None:
            out[M.COVERAGE] = train.curriculum_coverage
        if self.curriculum_failed_again is not None:
            out[M.CURRICULUM_FAILED_AGAIN] = self.curriculum_failed_again
        if self.validation is not None:
            out[M.VALIDATION_FAILURE_RATE] = self.validation.failure_rate
            out[M.VALIDATION_REWARD] = self.validation.mean_reward
        return out


def without_timings(value: object) -> object:
    """A record's model dump (``model_dump()``) without its timings: every field named
    ``*seconds``, at any depth. Two runs of one config and seed on one CPU model agree on the
    rest, however their phases were scheduled.

    Args:
        value: a dump (dicts, lists and plain values).
    """
    if isinstance(value, dict):
        return {k: without_timings(v) for k, v in value.items() if not k.endswith("seconds")}
    if isinstance(value, list):
        return [without_timings(v) for v in value]
    return value


def select_epoch(records: list[EpochRecord]) -> int:
    """The epoch whose policy a user would deploy: lowest validation failure rate, then highest
    validation reward, then the later epoch. Without validation results: the last epoch.

    It never looks at the test set, which therefore scores the chosen policy without bias.
    """
    if not records:
        raise ValueError("no committed epoch to select from")
    scored = [r for r in records if r.validation is not None]
    if not scored:
        return records[-1].epoch
    best = min(
        scored,
        key=lambda r: (r.validation.failure_rate, -r.validation.mean_reward, -r.epoch),  # type: ignore[union-attr]
    )
    return best.epoch


class FinalTest(_Record):
    """The final and the validation-selected policies on the larger final test set."""

    scenarios: int = Field(ge=1, description="Size of the final test set.")
    final_epoch: int | None = Field(
        None, ge=1, description="The last epoch, whose policy `final` is (None: not recorded)."
    )
    selected_epoch: int = Field(ge=1)
    final: EvaluationResult = Field(description="The last epoch's policy.")
    selected: EvaluationResult = Field(description="The selected epoch's policy.")


class WarmStart(_Record):
    """What a warm-started run (``init_from``, a retrain's champion) actually loaded."""

    source: str = Field(description="The checkpoint directory loaded (resolved path).")
    mlflow_run_id: str | None = Field(
        None, description="The MLflow run of the run directory it belongs to (None: none)."
    )
    config_hash: str | None = Field(
        None, description="That run's config hash (`RunConfig.config_hash`; None: no run)."
    )
    epoch: int | None = Field(None, description="Its epoch in that run (None: no run).")
    carried: str = Field("", description="What came over: policy, optimisers, replay buffer.")


class RunManifest(_Record):
    """The state of a run directory: its config, its MLflow run and the committed epochs."""

    config: RunConfig
    mlflow_run_id: str
    experiment_name: str
    tracking_uri: str | None = Field(
        None,
        description="The MLflow tracking URI the run logs to (resume uses it when "
        "MLFLOW_TRACKING_URI is not set, e.g. from another working directory).",
    )
    code_versions: list[str] = Field(
        default_factory=list,
        description="The code that wrote this run (`gc_lib.system.code_version`): the version "
        "that created it, then each other version a resume ran with, in order; a run made "
        "before this field existed has none, and 'unrecorded' first once resumed.",
    )
    hosts: list[str] = Field(
        default_factory=list,
        description="The machines that computed this run (`gc_lib.system.host`): the one that "
        "created it, then each other one a resume ran on, in order; a run made before this "
        "field existed has none, and 'unrecorded' first once resumed. Runs repeat to the last "
        "digit on one machine and library versions only.",
    )
    warm_start: WarmStart | None = Field(
        None, description="What the run's epoch 0 was loaded from (None: trained from scratch)."
    )
    epochs: list[EpochRecord] = Field(default_factory=list)
    registered_model: str | None = Field(None, description="models:/name/version once finished.")
    final_test: FinalTest | None = Field(
        None, description="Set once finished, when the config asks for a final test set."
    )

    @property
    def last_epoch(self) -> int:
        return self.epochs[-1].epoch if self.epochs else 0

    @property
    def selected_epoch(self) -> int:
        return select_epoch(self.epochs)

    @classmethod
    def load(cls, path: str | Path) -> RunManifest:
        return cls.model_validate_json(Path(path).read_text())


class RunHandle(_Record):
    """The reference pipeline stages pass around: where the run lives and its MLflow run."""

    run_dir: str
    mlflow_run_id: str
    next_epoch: int = Field(ge=1, description="First epoch not yet committed.")


class RunSummary(_Record):
    """What a finished training run returns (and the CLI prints)."""

    benchmark: str
    method: str
    label: str = Field(description="Row name in comparisons (the config's label or method).")
    seed: int
    run_dir: str
    mlflow_run_id: str
    experiment_name: str
    model_uri: str | None
    epochs: list[EpochRecord]
    final_test: FinalTest | None = None

    @property
    def final(self) -> EvaluationResult:
        return self.epochs[-1].evaluation

    @property
    def selected_epoch(self) -> int:
        return select_epoch(self.epochs)


class SeedEstimate(_Record):
    """One figure of a comparison row: its mean, standard error and every seed's value."""

    mean: float
    stderr: float = Field(ge=0, description="Over seeds; with one seed, that run's test-set s.e.")
    per_seed: list[float] = Field(description="Each seed's value, in seed order.")


class MethodResult(_Record):
    """One row of a comparison (a method or a labelled variant of one) over its seeds.

    ``failure_rate`` / ``reward`` are the last epoch's policy, ``selected_*`` the policy of the
    epoch chosen on the validation set; both on the final test set when the runs have one
    (``test_scenarios`` says how many scenarios), else on the per-epoch test set.
    """

    label: str = Field(description="Row name (the method, or a variant's label).")
    method: str
    seeds: int = Field(ge=1)
    run_ids: list[str]
    test_scenarios: int = Field(ge=1)
    reward: SeedEstimate
    failure_rate: SeedEstimate
    selected_reward: SeedEstimate
    selected_failure_rate: SeedEstimate
    selected_epochs: list[int] = Field(description="Each seed's validation-selected epoch.")
    failure_auc: SeedEstimate = Field(
        description="Area under the per-epoch test failure curve, divided by the epochs: the "
        "mean failure rate over training (lower: robust sooner)."
    )
    mean_genetic_distance: float = Field(ge=0, description="Training, mean over epochs, seeds.")
    curriculum_genetic_distance: float = Field(ge=0, description="Mean over epochs and seeds.")
    curriculum_coverage: float | None = Field(
        None, ge=0, le=1, description="Mean over epochs with a curriculum and seeds."
    )
    fallback_share: float = Field(0.0, ge=0, le=1, description="Mean over epochs and seeds.")
    bred_share: float = Field(
        0.0, ge=0, le=1, description="Curriculum share bred by the GA, mean over epochs, seeds."
    )
    env_steps: float = Field(ge=0, description="Mean env_steps_total at the last epoch.")
    stderr_over: str = Field(description="'seeds' or 'test set'.")


class FailedRun(_Record):
    """A run of a comparison that raised; the others went on without it."""

    run_dir: str
    error: str = Field(description="The error, in one line.")


class ComparisonSummary(_Record):
    """What a comparison of methods returns."""

    benchmark: str
    preset: str
    mlflow_run_id: str
    rows: list[MethodResult]
    runs: list[RunSummary]
    failed: list[FailedRun] = Field(default_factory=list)


class PairedDifference(_Record):
    """A row's failure rate minus the reference row's, start policy by start policy."""

    per_pair: list[float] = Field(description="Differences (fractions), in start order.")
    mean: float
    ci_low: float | None = Field(
        description="95 % t-interval of the mean difference (None: a single pair)."
    )
    ci_high: float | None
    wilcoxon_p: float = Field(ge=0, le=1, description="Wilcoxon signed-rank, two-sided.")
    fewer: int = Field(ge=0, description="Pairs where the row failed less than the reference.")
    more: int = Field(ge=0, description="Pairs where it failed more.")
    sign_p: float = Field(ge=0, le=1, description="Sign test of fewer vs more, two-sided.")


class PairedRow(_Record):
    """One row of a paired re-training against the reference row, on the same test set."""

    label: str
    reference: str
    pairs: int = Field(ge=1, description="Start policies both rows finished.")
    final: PairedDifference = Field(description="The last epoch's policies.")
    selected: PairedDifference = Field(description="The validation-selected policies.")
    final_reward: PairedDifference | None = Field(
        None, description="The last epoch's policies' mean reward, row minus reference."
    )
    selected_reward: PairedDifference | None = Field(
        None, description="The validation-selected policies' mean reward, row minus reference."
    )


class SeedInterval(_Record):
    """A row's mean over its seeds with the 95 % t-interval of that mean."""

    seeds: int = Field(ge=1)
    mean: float
    ci_low: float | None = Field(description="None with a single seed.")
    ci_high: float | None


class SeedDifference(_Record):
    """One figure of two from-scratch rows, compared over their (independent) seeds."""

    row: SeedInterval
    reference: SeedInterval
    apart: bool = Field(description="Both 95 % intervals exist and do not overlap.")
    difference: float = Field(description="Row's mean minus the reference's.")
    ci_low: float | None = Field(
        description="Welch's 95 % interval of the difference (None: fewer than two seeds in a "
        "row, or no spread in either)."
    )
    ci_high: float | None
    welch_p: float | None = Field(None, ge=0, le=1, description="Welch's t-test, two-sided.")
    mann_whitney_p: float = Field(
        ge=0,
        le=1,
        description="Mann-Whitney U, two-sided; exact (ties included) up to 200 000 splits "
        "of the pooled seeds (10 a row).",
    )
    ratio: float | None = Field(description="Row's mean over the reference's (None: that is 0).")


class SeedComparisonRow(_Record):
    """A from-scratch row against the reference row, seed-level (not paired: run ``k`` of
    two rows shares a seed number, not a start)."""

    label: str
    reference: str
    final: SeedDifference = Field(description="Failure rate of the last epoch's policies.")
    selected: SeedDifference = Field(description="Failure rate of the validation-selected ones.")
    final_reward: SeedDifference
    selected_reward: SeedDifference
