"""Run configuration: every knob of a training run, as validated, self-documenting data.

A `RunConfig` is what a Prefect flow run receives as its parameter, what the CLI builds from a
preset plus ``--set`` overrides, and what is logged to MLflow as params (flattened with dots).
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, field_validator

from schemas.benchmark import BenchmarkId

MethodId = Literal[
    "gc",
    "base",
    "gc-no-mutation",
    "gc-no-crossover",
    "random-failure",
    "single-run",
    "rarl",
    "rararl",
    "pr-mdp",
    "nr-mdp",
    "spdl",
    "fpo",
    "poet",
]
"""Training method (see `gc_lib.methods` and docs/methods.md)."""

ParentSelection = Literal["shorter", "literal", "uniform"]
TrainingOrder = Literal["generation", "shuffled"]


def _check_ent_coef(value: object) -> str | float:
    if value == "auto":
        return "auto"
    if isinstance(value, int | float) and not isinstance(value, bool) and value > 0:
        return float(value)
    raise ValueError(f"must be 'auto' or a number > 0, got {value!r}")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_assignment=True)


class EnvConfig(_Strict):
    """Benchmark environment settings shared by training, the GA and evaluation."""

    max_episode_steps: int = Field(
        1000,
        ge=1,
        description="Step budget of an episode; not reaching the goal within it is a failure.",
    )


class AgentConfig(_Strict):
    """Base RL algorithm (Stable-Baselines3) and its hyper-parameters."""

    algorithm: Literal["sac", "td3"] = Field(description="Base off-policy RL algorithm.")
    net_arch: list[Annotated[int, Field(ge=1)]] = Field(
        min_length=1, description="Hidden layer sizes of actor and critics (ReLU)."
    )
    learning_rate: float = Field(gt=0, description="Adam learning rate.")
    gamma: float = Field(gt=0, lt=1, description="Discount factor.")
    batch_size: int = Field(ge=1, description="Minibatch size of each gradient step.")
    buffer_size: int = Field(ge=1, description="Replay buffer capacity (transitions).")
    tau: float = Field(0.005, gt=0, le=1, description="Polyak coefficient of target networks.")
    learning_starts: int = Field(
        100, ge=0, description="Uniform random actions for this many steps before learning."
    )
    train_freq: int = Field(1, ge=1, description="Environment steps between updates.")
    gradient_steps: int = Field(1, ge=1, description="Gradient steps per update.")
    ent_coef: Annotated[str | float, BeforeValidator(_check_ent_coef)] = Field(
        "auto", description="SAC entropy coefficient; 'auto' learns it."
    )
    action_noise_std: float = Field(
        0.1, ge=0, description="TD3 Gaussian exploration noise (fraction of the action range)."
    )


class GAConfig(_Strict):
    """Curriculum generation by the genetic algorithm (paper, Algorithm 1)."""

    population_size: int = Field(100, ge=1, description="M_pop: genomes evaluated per iteration.")
    curriculum_size: int = Field(
        100, ge=1, description="M_train: failures collected before training starts."
    )
    mutation_prob: float = Field(
        0.1, ge=0, le=1, description="p_mu: chance each offspring is crossed with a random genome."
    )
    max_iterations: int = Field(
        20, ge=1, description="Cap on GA iterations per epoch (the curriculum may stay short)."
    )
    parent_selection: ParentSelection = Field(
        "shorter",
        description="'shorter' (the paper's text: shorter failures more likely), 'literal' (the "
        "printed equation 1/(max L - L + 1), which favours longer ones) or 'uniform'.",
    )
    training_order: TrainingOrder = Field(
        "generation",
        description="Order in which training episodes play a curriculum (gc, its ablations, "
        "spdl, fpo): "
        "'generation' (the order the search found them, the paper's) or 'shuffled' (a seeded "
        "permutation per epoch, so that an epoch with fewer episodes than curriculum "
        "scenarios also plays the later, evolved ones).",
    )


class BaselineConfig(_Strict):
    """Settings of the environment-controlling baselines (spdl, fpo, poet)."""

    performance_threshold: float | None = Field(
        None,
        description="SPDL's V_LB (return that counts as good enough to move on); None: the "
        "benchmark's lower reward threshold (LunarLander 100, BipedalWalker 50, Hopper/Walker "
        "1000).",
    )
    spdl_kl_bound: float = Field(
        0.05, gt=0, description="SPDL's ε: bound on KL(p_new || p_old) per update."
    )
    poet_reward_range: tuple[float, float] | None = Field(
        None,
        description="POET's minimal criterion [lower, upper]: a child env is admitted if its "
        "parent's agent scores within it; parents need >= lower. None: the paper's values "
        "(LunarLander 100-250, BipedalWalker 50-300, Hopper/Walker 1000-2000).",
    )
    poet_max_pairs: int = Field(4, ge=1, description="POET's cap on active (env, agent) pairs.")
    poet_interval: int = Field(
        2, ge=1, description="POET mutates environments and transfers agents every N epochs."
    )
    poet_mutation_std: float = Field(
        0.1, gt=0, description="POET's mutation: Gaussian step on each mutated difficulty."
    )


class AdversaryConfig(_Strict):
    """The second agent of the adversarial methods (rarl, rararl, pr-mdp, nr-mdp)."""

    alpha: float | None = Field(
        None,
        ge=0,
        le=1,
        description="Adversary strength: RARL force as a fraction of the robot's weight, "
        "PR-MDP takeover probability, NR-MDP mixing weight (unused by RARARL, whose adversary "
        "takes full control on its turns). None: the paper's selected value (RARL 0.1, PR-MDP "
        "0.1, NR-MDP 0.05).",
    )
    steps_ratio: float = Field(
        1.0, gt=0, description="Adversary training steps per protagonist training step."
    )
    turn_interval: int = Field(
        10,
        ge=1,
        description="RARARL's ξ: protagonist steps per adversary step (the adversary takes full "
        "control for one step after every ξ; the paper selected ξ = 10).",
    )
    risk_weight: float = Field(
        0.1, ge=0, description="RARARL's λ: weight of Var(Q) in action choice (Pan et al.: 0.1)."
    )
    ensemble_size: int = Field(
        5, ge=2, description="RARARL's number of critics (risk = their variance)."
    )


class CompareConfig(_Strict):
    """A comparison: every method × seed trained with one preset, then tabulated."""

    benchmark: BenchmarkId = Field(description="Benchmark to compare on.")
    methods: list[MethodId] = Field(min_length=1, description="Methods, in table order.")
    seeds: int = Field(1, ge=1, description="Seeds 0..seeds-1 per method.")
    preset: str = Field("demo", description="Preset every run starts from.")
    overrides: dict[str, Any] = Field(
        default_factory=dict, description="Dotted config overrides applied to every run."
    )

    @field_validator("methods")
    @classmethod
    def _unique(cls, methods: list[str]) -> list[str]:
        if len(set(methods)) != len(methods):
            raise ValueError(f"methods must be distinct, got {methods}")
        return methods


class RunConfig(_Strict):
    """One training run: a method on a benchmark with one seed, for a number of epochs."""

    benchmark: BenchmarkId = Field(description="Benchmark to train on.")
    method: MethodId = Field("gc", description="Training method (see docs/methods.md).")
    preset: str = Field("custom", description="Name of the preset this config started from.")
    seed: int = Field(0, ge=0, le=2**31 - 1, description="Run seed (agent, GA, scenarios).")
    epochs: int = Field(ge=1, description="Epochs of GA + training + evaluation.")
    steps_per_epoch: int = Field(ge=1, description="Environment steps of training per epoch.")
    test_set_size: int = Field(ge=1, description="Held-out random scenarios for evaluation.")
    rollout_envs: int = Field(
        100, ge=1, description="Environments stepped together (one batched policy call a step)."
    )
    render_failures: int = Field(
        2, ge=0, description="Failing test scenarios rendered to GIF and logged to MLflow."
    )
    render_every: int = Field(1, ge=1, description="Render failures every this many epochs.")
    env: EnvConfig = Field(default_factory=EnvConfig)
    agent: AgentConfig
    ga: GAConfig = Field(default_factory=GAConfig)
    adversary: AdversaryConfig = Field(default_factory=AdversaryConfig)
    baselines: BaselineConfig = Field(default_factory=BaselineConfig)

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
