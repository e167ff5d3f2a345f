"""Run configuration: every knob of a training run, as validated, self-documenting data.

A `RunConfig` is what a Prefect flow run receives as its parameter, what the CLI builds from a
preset plus ``--set`` overrides, and what is logged to MLflow as params (flattened with dots).

Longer than this project's other modules on purpose: every section of the config (and the
comparison built from configs) is here, each field with its description, so that one file
reads as the whole reference (docs/config.md is generated from it).
"""

from __future__ import annotations

import hashlib
from typing import Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, field_validator, model_validator

from schemas.benchmark import CONTROLLER_BENCHMARKS, EPISODE_BUDGETS, BenchmarkId, is_builtin

MethodId = Annotated[str, Field(pattern=r"^[a-z][a-z0-9-]*$")]
"""A training method's id: one of `gc_lib.methods.registry.METHODS` (``gcurriculum methods``
lists them; docs/methods.md describes them). Which methods exist, and which configs each can
run, is checked there (`gc_lib.methods.registry.check`), not in these schemas."""

ParentSelection = Literal["shorter", "literal", "uniform"]
Consumption = Literal["generation", "shuffled", "sized"]
BreedOn = Literal["realised", "raw"]
CurriculumSelection = Literal["found", "learnability"]
CurriculumPreference = Literal["first", "latest"]
LABEL_PATTERN = r"^[a-z0-9][a-z0-9._+-]*$"


def _check_ent_coef(value: object) -> str | float:
    if value == "auto":
        return "auto"
    if isinstance(value, int | float) and not isinstance(value, bool) and value > 0:
        return float(value)
    raise ValueError(f"must be 'auto' or a number > 0, got {value!r}")


def _a_number(value: Any) -> Any:
    """A number field takes a number: pydantic would take ``true`` as 1 and the text ``"5"``
    as 5 (a TOML spec's quoted value, a JSON string), so those are refused here."""
    if isinstance(value, bool):
        raise ValueError(f"expected a number, got the boolean {str(value).lower()}")
    if isinstance(value, str):
        raise ValueError(f"expected a number, got the text {value!r}")
    return value


Int = Annotated[int, BeforeValidator(_a_number)]
"""An integer field: neither ``true`` nor ``"5"``."""
Real = Annotated[float, BeforeValidator(_a_number)]
"""A float field: neither ``true`` nor ``"0.1"``."""


MAX_SCENARIOS = 1_000_000
"""The most scenarios one population, curriculum or held-out set may hold: each is a list of
genomes in memory and on disk, played every epoch (the paper's largest is 2500)."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_assignment=True, allow_inf_nan=False)

    @model_validator(mode="before")
    @classmethod
    def _known_keys(cls, data: Any) -> Any:
        """An unknown key is named with the keys this section knows (pydantic says only
        "Extra inputs are not permitted")."""
        if isinstance(data, dict):
            unknown = [key for key in data if key not in cls.model_fields]
            if unknown:
                known = ", ".join(cls.model_fields)
                raise ValueError(f"{unknown[0]}: unknown field (known: {known})")
        return data


FailureKind = Literal["terminated", "return_below", "info_key", "function"]


class FailureSpec(_Strict):
    """When an episode of a gymnasium environment counts as a failure (built-in benchmarks
    define their own). Checked when the episode ends; ``timeout`` says what a time-limit
    truncation that the predicate does not already fail counts as."""

    kind: FailureKind = Field(
        "terminated",
        description="'terminated': the environment terminated the episode (crash, fall...); "
        "'return_below': the episode's return is below `threshold`; 'info_key': the last "
        "step's info[`key`] is true; 'function': `function`(info, episode_return, terminated, "
        "truncated, length) returns true.",
    )
    threshold: Real | None = Field(None, description="return_below: the return threshold.")
    key: str | None = Field(None, min_length=1, description="info_key: the info entry.")
    function: str | None = Field(
        None,
        pattern=r"^[A-Za-z_][\w.]*:[A-Za-z_]\w*$",
        description="function: 'package.module:function', imported when the env is made.",
    )
    timeout: Literal["success", "failure"] = Field(
        "success", description="What a truncated episode the predicate passes counts as."
    )

    @model_validator(mode="after")
    def _complete(self) -> FailureSpec:
        needs = {"return_below": "threshold", "info_key": "key", "function": "function"}
        field = needs.get(self.kind)
        if field is not None and getattr(self, field) is None:
            raise ValueError(f"kind {self.kind!r} needs {field}")
        return self

    @classmethod
    def parse(cls, text: str) -> FailureSpec:
        """The command line's form: ``terminated``, ``return_below=-400``, ``info=KEY``,
        ``function=module:fn``, each optionally followed by ``,timeout=failure``."""
        fields: dict[str, object] = {}
        for part in (p.strip() for p in text.split(",") if p.strip()):
            name, _, value = part.partition("=")
            if name in ("return_below", "info", "function", "timeout") and not value:
                raise ValueError(f"{name} needs a value ({name}=...)")
            if name == "terminated" and not value:
                fields["kind"] = "terminated"
            elif name == "return_below":
                try:
                    fields.update(kind="return_below", threshold=float(value))
                except ValueError:
                    raise ValueError(f"return_below: {value!r} is not a number") from None
            elif name == "info":
                fields.update(kind="info_key", key=value)
            elif name == "function":
                fields.update(kind="function", function=value)
            elif name == "timeout":
                fields["timeout"] = value
            else:
                raise ValueError(
                    f"unknown part {part!r} (use terminated, return_below=R, info=KEY, "
                    "function=module:fn, and optionally timeout=success|failure)"
                )
        if "kind" not in fields:
            raise ValueError(
                f"{text!r} names no rule (give one of terminated, return_below=R, info=KEY, "
                "function=module:fn)"
            )
        return cls.model_validate(fields)


class EnvConfig(_Strict):
    """Benchmark environment settings shared by training, the GA and evaluation."""

    max_episode_steps: Int | None = Field(
        None,
        ge=1,
        description="Step budget of an episode; not reaching the goal within it is a failure. "
        "None: the benchmark's stock budget (2000 for the BipedalWalkers, 1000 for the other "
        "built-in benchmarks, a gymnasium environment's registered time limit).",
    )
    failure: FailureSpec | None = Field(
        None,
        description="Gymnasium environments only: when an episode is a failure (None: when "
        "the environment terminates it).",
    )
    scenario_steps: list[Annotated[Int, Field(ge=0)]] = Field(
        default_factory=list,
        description="Gymnasium environments only: steps at which the environment's np_random "
        "draws are scenario too (e.g. a gust of wind at step 50), besides those at reset.",
    )


BackendId = Literal["sb3", "sbx"]
"""Who computes the agent: ``sb3`` (Stable-Baselines3 on PyTorch) or ``sbx`` (SBX, the SB3
team's JAX port with SB3's API; see `gc_lib.rl.backends`)."""


class AgentConfig(_Strict):
    """Base RL algorithm (SAC or TD3, on Stable-Baselines3 or SBX) and its hyper-parameters."""

    algorithm: Literal["sac", "td3"] = Field(description="Base off-policy RL algorithm.")
    backend: BackendId = Field(
        "sb3",
        description="Training backend: 'sbx' (JAX, jit-compiled updates; every preset's "
        "choice) or 'sb3' (PyTorch; needed by rararl). Both save the same checkpoint files. "
        "The default 'sb3' is what runs recorded before this field existed used.",
    )
    net_arch: list[Annotated[Int, Field(ge=1)]] = Field(
        min_length=1, description="Hidden layer sizes of actor and critics (ReLU)."
    )
    learning_rate: Real = Field(gt=0, description="Adam learning rate.")
    gamma: Real = Field(gt=0, lt=1, description="Discount factor.")
    batch_size: Int = Field(ge=1, description="Minibatch size of each gradient step.")
    buffer_size: Int = Field(ge=1, description="Replay buffer capacity (transitions).")
    tau: Real = Field(0.005, gt=0, le=1, description="Polyak coefficient of target networks.")
    learning_starts: Int = Field(
        100, ge=0, description="Uniform random actions for this many steps before learning."
    )
    train_freq: Int = Field(1, ge=1, description="Environment steps between updates.")
    gradient_steps: Int = Field(1, ge=1, description="Gradient steps per update.")
    ent_coef: Annotated[str | float, BeforeValidator(_check_ent_coef)] = Field(
        "auto", description="SAC entropy coefficient; 'auto' learns it."
    )
    action_noise_std: Real = Field(
        0.1, ge=0, description="TD3 Gaussian exploration noise (fraction of the action range)."
    )
    warmup_actions: Literal["random", "heuristic"] = Field(
        "random",
        description="The actions of the first learning_starts steps: 'random' (uniform, SB3's) "
        "or 'heuristic' (the benchmark's hand-written controller, so the replay buffer starts "
        "with demonstrations; LunarLander only: gymnasium's heuristic lander). Every method's "
        "protagonist takes them (each POET pair's agent too); an adversary explores uniformly.",
    )
    recent_replay_share: Real = Field(
        0.0,
        ge=0,
        le=1,
        description="Share of each gradient batch drawn from the transitions of the epoch being "
        "trained (its curriculum's play), the rest uniformly from the whole replay buffer; 0 "
        "(the paper's and SB3's uniform replay) unless set. Not in the paper: a variant that "
        "trains harder on what the epoch played (gc_lib.rl.recent_replay).",
    )


class GAConfig(_Strict):
    """Curriculum generation by the genetic algorithm (paper, Algorithm 1)."""

    population_size: Int = Field(
        100, ge=1, le=MAX_SCENARIOS, description="M_pop: genomes evaluated per iteration."
    )
    curriculum_size: Int = Field(
        100,
        ge=1,
        le=MAX_SCENARIOS,
        description="M_train: failures collected before training starts.",
    )
    mutation_prob: Real = Field(
        0.1, ge=0, le=1, description="p_mu: chance each offspring is crossed with a random genome."
    )
    max_iterations: Int = Field(
        20, ge=1, description="Cap on GA iterations per epoch (the curriculum may stay short)."
    )
    parent_selection: ParentSelection = Field(
        "shorter",
        description="'shorter' (the paper's text: shorter failures more likely), 'literal' (the "
        "printed equation 1/(max L - L + 1), which favours longer ones) or 'uniform'.",
    )
    consumption: Consumption = Field(
        "generation",
        description="How training consumes a curriculum (gc, its ablations, spdl, fpo); the "
        "default is the rule that failed least in the evidence experiment (docs/results.md). "
        "'generation': the curriculum_size failures in the order the search found them, one per "
        "episode (the paper's order; an epoch with fewer episodes than scenarios never plays the "
        "tail, which holds the evolved ones). 'shuffled': the same scenarios in a seeded random "
        "order. 'sized': the curriculum is capped at the number of episodes the epoch is "
        "expected to play (steps_per_epoch / the mean length of the frozen policy's failing "
        "episodes, measured by the search), so each scenario is played about once per epoch, "
        "in a seeded random order (the paper sizes its curriculum as 'how many times the "
        "simulators are reset per epoch'). See curriculum_coverage in the metrics.",
    )
    breed_on: BreedOn = Field(
        "realised",
        description="What the GA breeds from a failing scenario: 'realised' (every draw the "
        "episode made, fallback draws included, unused genes dropped) or 'raw' (the genes as "
        "bred, whose missing draws come from the seed's stream).",
    )
    random_share: Real = Field(
        0.0,
        ge=0,
        lt=1,
        description="Share of training episodes that play a fresh random scenario instead of "
        "the next curriculum scenario (as prioritized level replay mixes new levels in); 0: "
        "the paper's method.",
    )
    min_iterations: Int = Field(
        1,
        ge=1,
        description="GA iterations run even when the first ones already fill the curriculum "
        "(1: stop as soon as it is full, the paper's). With more, bred populations are "
        "searched too; see prefer.",
    )
    prefer: CurriculumPreference = Field(
        "first",
        description="Which failures make the curriculum when the search found more: 'first' "
        "(in the order found, the paper's: the first population's come first) or 'latest' "
        "(the last iterations' first: what crossover and mutation produced).",
    )
    seed_population: bool = Field(
        False,
        description="Start each epoch's GA from the previous epoch's curriculum (realised; "
        "topped up with random genomes to population_size) instead of a random population: the "
        "scenarios that still fail go straight into the new curriculum.",
    )
    selection: CurriculumSelection = Field(
        "found",
        description="Which failures make the curriculum: 'found' (the first curriculum_size "
        "found, the paper's) or 'learnability' (search until learnability_pool × "
        "curriculum_size failures, estimate each one's success probability p with "
        "learnability_rollouts episodes of the stochastic policy, keep the highest p(1 - p): "
        "Sampling For Learnability, Rutherford et al. 2024).",
    )
    learnability_pool: Real = Field(
        2.0, ge=1, description="selection='learnability': failures searched per kept one."
    )
    learnability_rollouts: Int = Field(
        4, ge=2, description="selection='learnability': stochastic episodes per failure."
    )

    @model_validator(mode="after")
    def _iterations_in_order(self) -> GAConfig:
        if self.min_iterations > self.max_iterations:
            raise ValueError(
                f"min_iterations: {self.min_iterations} is more than max_iterations "
                f"({self.max_iterations})"
            )
        return self


class BaselineConfig(_Strict):
    """Settings of the environment-controlling baselines (spdl, fpo, poet)."""

    performance_threshold: Real | None = Field(
        None,
        description="SPDL's V_LB (return that counts as good enough to move on); None: the "
        "benchmark's lower reward threshold (LunarLander 100, BipedalWalker 50, Hopper/Walker "
        "1000).",
    )
    spdl_kl_bound: Real = Field(
        0.05, gt=0, description="SPDL's ε: bound on KL(p_new || p_old) per update."
    )
    poet_reward_range: tuple[Real, Real] | None = Field(
        None,
        description="POET's minimal criterion [lower, upper]: a child env is admitted if its "
        "parent's agent scores within it; parents need >= lower. None: the paper's values "
        "(LunarLander 100-250, BipedalWalker 50-300, Hopper/Walker 1000-2000).",
    )
    poet_max_pairs: Int = Field(4, ge=1, description="POET's cap on active (env, agent) pairs.")
    poet_interval: Int = Field(
        2, ge=1, description="POET mutates environments and transfers agents every N epochs."
    )
    poet_mutation_std: Real = Field(
        0.1, gt=0, description="POET's mutation: Gaussian step on each mutated difficulty."
    )

    @model_validator(mode="after")
    def _range_in_order(self) -> BaselineConfig:
        bounds = self.poet_reward_range
        if bounds is not None and not bounds[0] < bounds[1]:
            raise ValueError(
                f"poet_reward_range: the lower bound {bounds[0]:g} must be below the upper "
                f"{bounds[1]:g}"
            )
        return self


class AdversaryConfig(_Strict):
    """The second agent of the adversarial methods (rarl, rararl, pr-mdp, nr-mdp)."""

    alpha: Real | None = Field(
        None,
        ge=0,
        le=1,
        description="Adversary strength: RARL force as a fraction of the robot's weight, "
        "PR-MDP takeover probability, NR-MDP mixing weight (unused by RARARL, whose adversary "
        "takes full control on its turns). None: the paper's selected value (RARL 0.1, PR-MDP "
        "0.1, NR-MDP 0.05).",
    )
    steps_ratio: Real = Field(
        1.0, gt=0, description="Adversary training steps per protagonist training step."
    )
    turn_interval: Int = Field(
        10,
        ge=1,
        description="RARARL's ξ: protagonist steps per adversary step (the adversary takes full "
        "control for one step after every ξ; the paper selected ξ = 10).",
    )
    risk_weight: Real = Field(
        0.1, ge=0, description="RARARL's λ: weight of Var(Q) in action choice (Pan et al.: 0.1)."
    )
    ensemble_size: Int = Field(
        5, ge=2, description="RARARL's number of critics (risk = their variance)."
    )


class Variant(_Strict):
    """One row of a comparison: a method with its own overrides (and seed count or list)."""

    label: str = Field(
        pattern=LABEL_PATTERN, description="Row name; also names its runs' directories."
    )
    method: MethodId = Field(description="Training method.")
    seeds: Annotated[Int, Field(ge=1)] | list[Annotated[Int, Field(ge=0)]] | None = Field(
        None,
        description="Seeds 0..seeds-1, or the seeds listed (with starts: the starts this row "
        "continues, e.g. [2, 3, 4] when the other starts' run directories are gone); None: the "
        "comparison's.",
    )
    overrides: dict[str, Any] = Field(
        default_factory=dict,
        description="Dotted config overrides of this row, applied after the comparison's.",
    )

    @field_validator("seeds")
    @classmethod
    def _seed_list(cls, seeds: int | list[int] | None) -> int | list[int] | None:
        if not isinstance(seeds, list):
            return seeds
        if not seeds:
            raise ValueError("seeds: an empty list (give at least one seed)")
        repeated = sorted({s for s in seeds if seeds.count(s) > 1})
        if repeated:
            raise ValueError(f"seeds: seed {repeated[0]} listed twice")
        return sorted(seeds)


class CompareConfig(_Strict):
    """A comparison: every method (or variant) × seed trained with one preset, then tabulated.

    ``methods`` are rows named after their method; ``variants`` add rows with their own
    overrides, e.g. ``{label = "gc-generation", method = "gc", overrides =
    {"ga.consumption" = "generation"}}``. Runs are trained seed by seed (seed 0 of every row,
    then seed 1, ...), so an interrupted comparison has the most rows covered.

    **Paired re-training**: with ``starts``, seed ``k`` of every row warm-starts from
    ``starts[k]`` (``init_from``), so the rows continue the same policies with the same seeds,
    and the tables add each row's paired differences to ``paired_with``, start by start.
    From scratch, the tables compare each row with ``compared_with`` over seeds instead.
    """

    benchmark: BenchmarkId = Field(description="Benchmark to compare on.")
    methods: list[MethodId] = Field(default_factory=list, description="Methods, in table order.")
    variants: list[Variant] = Field(
        default_factory=list, description="Further rows (after the methods), in table order."
    )
    seeds: Int = Field(1, ge=1, description="Seeds 0..seeds-1 per row (unless a row says).")
    preset: str = Field("demo", description="Preset every run starts from.")
    overrides: dict[str, Any] = Field(
        default_factory=dict, description="Dotted config overrides applied to every run."
    )
    starts: list[Annotated[str, Field(min_length=1)]] = Field(
        default_factory=list,
        description="Paired re-training: seed k of every row starts from starts[k], a "
        "checkpoint directory (policy.zip, with its optimisers and replay buffer where kept) "
        "or a run directory (its validation-selected epoch). Empty: every run from scratch.",
    )
    paired_with: str | None = Field(
        None,
        description="With starts: the row every other row is compared with, start by start "
        "(its label; None: the first row).",
    )
    compared_with: str | None = Field(
        None,
        description="From scratch (no starts): the row every other row is compared with over "
        "seeds (95 % intervals, Welch's and Mann-Whitney tests, ratio of the means; its label; "
        "None: the first row). With starts, paired_with does this start by start.",
    )
    also_paired: list[tuple[str, str]] = Field(
        default_factory=list,
        description="With starts: further (row, reference) pairs tabulated start by start, "
        'beside every row against paired_with, e.g. [["gc-recent", "gc"]] for a variant '
        "against its own method.",
    )

    @model_validator(mode="after")
    def _rows(self) -> CompareConfig:
        labels = [row.label for row in self.rows()]
        if not labels:
            raise ValueError("a comparison needs at least one method or variant")
        if len(set(labels)) != len(labels):
            raise ValueError(f"row labels must be distinct, got {labels}")
        if self.starts:
            for row in self.rows():
                beyond = [s for s in self.seeds_of(row) if s >= len(self.starts)]
                if beyond and isinstance(row.seeds, list):
                    raise ValueError(
                        f"starts: {len(self.starts)} start policies (0..{len(self.starts) - 1}), "
                        f"but {row.label} lists seed {beyond[0]}"
                    )
                if beyond:
                    raise ValueError(
                        f"starts: {len(self.starts)} start policies, but {row.label} asks for "
                        f"{len(self.seeds_of(row))} seeds"
                    )
            if "init_from" in self.overrides or any(
                "init_from" in r.overrides for r in self.rows()
            ):
                raise ValueError("starts: init_from comes from starts, not from an override")
        if self.paired_with is not None:
            if not self.starts:
                raise ValueError("paired_with: only with starts (paired re-training)")
            if self.paired_with not in labels:
                raise ValueError(f"paired_with: no row {self.paired_with!r} (rows: {labels})")
        if self.compared_with is not None:
            if self.starts:
                raise ValueError(
                    "compared_with: only from scratch (with starts, paired_with compares start "
                    "by start)"
                )
            if self.compared_with not in labels:
                raise ValueError(f"compared_with: no row {self.compared_with!r} (rows: {labels})")
        if self.also_paired and not self.starts:
            raise ValueError("also_paired: only with starts (paired re-training)")
        for row, reference in self.also_paired:
            for label in (row, reference):
                if label not in labels:
                    raise ValueError(f"also_paired: no row {label!r} (rows: {labels})")
            if row == reference:
                raise ValueError(f"also_paired: {row!r} paired with itself")
        return self

    @property
    def reference(self) -> str | None:
        """The row paired differences are taken against (None: not a paired design)."""
        return (self.paired_with or self.labels()[0]) if self.starts else None

    def pairs(self) -> list[tuple[str, str]]:
        """The (row, reference) pairs the paired table holds: every row against `reference`,
        then ``also_paired`` (none without starts)."""
        reference = self.reference
        if reference is None:
            return []
        pairs = self._against(reference)
        return pairs + [p for p in self.also_paired if p not in pairs]

    def _against(self, reference: str) -> list[tuple[str, str]]:
        """(row, reference) for every other row, in table order."""
        return [(label, reference) for label in self.labels() if label != reference]

    def seed_pairs(self) -> list[tuple[str, str]]:
        """From scratch: every row against ``compared_with`` (or the first row), compared over
        seeds; none with starts (`pairs` holds those) or with a single row."""
        if self.starts:
            return []
        return self._against(self.compared_with or self.labels()[0])

    def rows(self) -> list[Variant]:
        """Every row, methods first."""
        return [Variant(label=m, method=m) for m in self.methods] + list(self.variants)

    def labels(self) -> list[str]:
        return [row.label for row in self.rows()]

    def seeds_of(self, row: Variant) -> list[int]:
        """The seeds ``row`` trains (with starts: the starts it continues), ascending."""
        if isinstance(row.seeds, list):
            return row.seeds
        return list(range(row.seeds or self.seeds))

    def grid_seeds(self) -> list[int]:
        """Every seed some row trains, ascending."""
        return sorted({seed for row in self.rows() for seed in self.seeds_of(row)})


class RunConfig(_Strict):
    """One training run: a method on a benchmark with one seed, for a number of epochs."""

    benchmark: BenchmarkId = Field(description="Benchmark to train on.")
    method: MethodId = Field("gc", description="Training method (see docs/methods.md).")
    label: str | None = Field(
        None,
        pattern=LABEL_PATTERN,
        description="Name of this variant in comparisons and the MLflow run name (e.g. "
        "gc-generation for gc with another consumption rule); None: the method.",
    )
    preset: str = Field("custom", description="Name of the preset this config started from.")
    seed: Int = Field(0, ge=0, le=2**31 - 1, description="Run seed (agent, GA, scenarios).")
    epochs: Int = Field(ge=1, description="Epochs of GA + training + evaluation.")
    steps_per_epoch: Int = Field(ge=1, description="Environment steps of training per epoch.")
    test_set_size: Int = Field(
        ge=1, le=MAX_SCENARIOS, description="Held-out random scenarios for evaluation."
    )
    validation_set_size: Int = Field(
        0,
        ge=0,
        le=MAX_SCENARIOS,
        description="Random scenarios, apart from the test set, every epoch's policy is also "
        "scored on; the epoch with the lowest validation failure rate is the run's selected "
        "policy (the one registered). 0: no validation, the last epoch is selected.",
    )
    final_test_set_size: Int = Field(
        0,
        ge=0,
        le=MAX_SCENARIOS,
        description="After the last epoch, the final and the selected policy are tested on "
        "this many held-out scenarios (the test set's seeds, extended). 0: not done.",
    )
    rollout_envs: Int = Field(
        100,
        ge=1,
        le=10_000,
        description="Environments stepped together (one batched policy call a step).",
    )
    render_failures: Int = Field(
        2, ge=0, description="Failing test scenarios rendered to GIF and logged to MLflow."
    )
    render_every: Int = Field(1, ge=1, description="Render failures every this many epochs.")
    init_from: str | None = Field(
        None,
        description="Checkpoint directory the run starts from instead of an untrained agent "
        "(policy.zip with its optimiser state, and policy.buffer.pkl where kept), or a run "
        "directory (its validation-selected epoch): a warm start, as `gcurriculum retrain` "
        "does from the champion.",
    )
    env: EnvConfig = Field(default_factory=EnvConfig)
    agent: AgentConfig
    ga: GAConfig = Field(default_factory=GAConfig)
    adversary: AdversaryConfig = Field(default_factory=AdversaryConfig)
    baselines: BaselineConfig = Field(default_factory=BaselineConfig)

    @model_validator(mode="after")
    def _benchmark_budget(self) -> RunConfig:
        if self.agent.warmup_actions == "heuristic" and self.benchmark not in CONTROLLER_BENCHMARKS:
            raise ValueError(
                f"agent.warmup_actions: {self.benchmark} has no hand-written controller "
                f"(only {', '.join(CONTROLLER_BENCHMARKS)} has); use 'random'"
            )
        if is_builtin(self.benchmark):
            if self.env.failure is not None or self.env.scenario_steps:
                raise ValueError(
                    f"env: {self.benchmark} defines its own failure and scenario; "
                    "env.failure and env.scenario_steps are for gymnasium environments"
                )
            if self.env.max_episode_steps is None:
                self.env = EnvConfig(max_episode_steps=EPISODE_BUDGETS[self.benchmark])
        return self

    @property
    def name(self) -> str:
        """The variant's name: ``label``, else the method."""
        return self.label or self.method

    @property
    def max_episode_steps(self) -> int | None:
        """The episode step budget (None: a gymnasium environment's registered time limit)."""
        return self.env.max_episode_steps

    def config_hash(self) -> str:
        """16 hex digits of the SHA-256 of the config's JSON: equal configs, equal hashes."""
        return hashlib.sha256(self.model_dump_json().encode()).hexdigest()[:16]

    def flat_params(self) -> dict[str, str]:
        """Every field as ``dotted.name -> str(value)``, for MLflow params."""
        out: dict[str, str] = {}

        def walk(prefix: str, value: object) -> None:
            if isinstance(value, dict):
                for key, sub in value.items():
                    walk(f"{prefix}.{key}" if prefix else key, sub)
            else:
                out[prefix] = str(value)

        walk("", self.model_dump(mode="json"))
        return out
