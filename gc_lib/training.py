"""One training epoch: the agent continues from the previous epoch's checkpoint on a schedule.

The agent (and the adversary of adversarial methods), its optimiser states and its replay
buffer carry across epochs through the checkpoint directories; each epoch's randomness is
reseeded from ``(run seed, epoch)``, so an epoch trains the same whether the run was
interrupted before it or not.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.vec_env import DummyVecEnv

from gc_lib.adversarial import (
    ADVERSARIES,
    AdversaryGame,
    AgainstAdversary,
    AsAdversary,
    adversary_alpha,
)
from gc_lib.agents import (
    ADVERSARY,
    BUFFER_SUFFIX,
    POLICY,
    POLICY_FILE,
    load_agent,
    make_agent,
    save_checkpoint,
)
from gc_lib.backends import zip_identity
from gc_lib.benchmarks import make_env
from gc_lib.policies import SB3Policy
from gc_lib.risk import RISK_ALGORITHMS
from gc_lib.scenarios import ScenarioSampler
from gc_lib.schedules import RandomSchedule, ScenarioSchedule, ScheduledScenarios
from gc_lib.seeding import agent_seed, stream
from schemas import Genome
from schemas.benchmark import is_builtin
from schemas.config import FailureSpec, RunConfig
from schemas.results import TrainStats

ProgressFn = Callable[[int, int], None]


@dataclass
class TrainingRequest:
    """Everything a method needs to train one epoch (the training side's counterpart of
    `gc_lib.curriculum_generation.CurriculumRequest`)."""

    config: RunConfig
    epoch: int
    curriculum: list[Genome]
    """The epoch's curriculum as training plays it (realised scenarios); empty: none."""
    state: dict[str, Any] | None
    """The method's search state after this epoch's search (POET's pairs)."""
    previous: Path
    """Checkpoint directory training continues from (epoch - 1)."""
    output: Path
    """Checkpoint directory the trained agent(s) go to."""
    progress: ProgressFn | None = None


def env_kwargs(config: RunConfig) -> dict[str, Any]:
    """Keyword arguments every benchmark environment of this run is built with."""
    kwargs: dict[str, Any] = {}
    if config.max_episode_steps is not None:
        kwargs["max_episode_steps"] = config.max_episode_steps
    if not is_builtin(config.benchmark):
        kwargs["failure"] = config.env.failure
        kwargs["scenario_steps"] = config.env.scenario_steps
    return kwargs


def env_record(config: RunConfig) -> dict[str, Any]:
    """`env_kwargs` as JSON-ready data, to travel with a registered model (its
    ``model_config`` and a version tag) so that whoever loads it plays the run's episodes."""
    record = dict(env_kwargs(config))
    if "failure" in record:
        record["failure"] = record["failure"].model_dump(mode="json")
        record["scenario_steps"] = list(record["scenario_steps"])
    return record


def env_kwargs_of_record(record: dict[str, Any] | None) -> dict[str, Any]:
    """The inverse of `env_record` (None or empty: the benchmark's defaults)."""
    kwargs = dict(record or {})
    if "failure" in kwargs:
        kwargs["failure"] = FailureSpec.model_validate(kwargs["failure"])
        kwargs["scenario_steps"] = tuple(kwargs.get("scenario_steps", ()))
    return kwargs


class _Progress(BaseCallback):
    """Reports ``(steps done, steps total)`` of the epoch about ten times."""

    def __init__(self, total: int, report: ProgressFn) -> None:
        super().__init__()
        self.total = total
        self.report = report
        self.every = max(1, total // 10)
        self.start = 0

    def _on_training_start(self) -> None:
        self.start = self.model.num_timesteps

    def _on_step(self) -> bool:
        done = self.model.num_timesteps - self.start
        if done % self.every == 0 or done == self.total:
            self.report(done, self.total)
        return True


def scheduled_env(config: RunConfig, schedule: ScenarioSchedule) -> ScheduledScenarios:
    return ScheduledScenarios(make_env(config.benchmark, **env_kwargs(config)), schedule)


def _adversary_schedule(config: RunConfig, epoch: int) -> RandomSchedule:
    return RandomSchedule(
        ScenarioSampler(config.benchmark), stream(config.seed, "adversary", epoch)
    )


def _game(config: RunConfig, env: gym.Env, epoch: int) -> AdversaryGame:
    spec = ADVERSARIES[config.method]
    return AdversaryGame(
        env,
        spec.kind,
        adversary_alpha(config),
        stream(config.seed, "game", epoch),
        turn_interval=config.adversary.turn_interval,
    )


def _agent_class(config: RunConfig) -> type[OffPolicyAlgorithm] | None:
    """RARARL's risk-sensitive class for the run's algorithm, else None (plain SAC / TD3)."""
    spec = ADVERSARIES.get(config.method)
    return RISK_ALGORITHMS[config.agent.algorithm] if spec is not None and spec.risk else None


def _fresh_agent(
    config: RunConfig, env: gym.Env, seed: int, risk_sign: float
) -> OffPolicyAlgorithm:
    cls = _agent_class(config)
    kwargs = {"n_critics": config.adversary.ensemble_size} if cls is not None else None
    model = make_agent(config.agent, DummyVecEnv([lambda: env]), seed, kwargs, cls)
    if cls is not None:
        model.configure_risk(risk_sign, config.adversary.risk_weight)  # type: ignore[attr-defined]
    return model


def initial_checkpoint(config: RunConfig, directory: Path) -> None:
    """The untrained agent(s) of a run (epoch 0), with empty replay buffers."""
    schedule = RandomSchedule(ScenarioSampler(config.benchmark), np.random.default_rng(0))
    env = scheduled_env(config, schedule)
    model = _fresh_agent(config, env, agent_seed(config.seed, 0), risk_sign=-1.0)
    save_checkpoint(model, directory, with_buffer=True)
    if config.method in ADVERSARIES:
        adversary_env = AsAdversary(env, _game(config, env, 0), SB3Policy(model))
        adversary = _fresh_agent(config, adversary_env, agent_seed(config.seed, 0) + 1, 1.0)
        save_checkpoint(adversary, directory, with_buffer=True, name=ADVERSARY)
    env.close()


def warm_start_source(config: RunConfig) -> Path:
    """The checkpoint directory ``config.init_from`` names, checked before anything is written:
    ValueError (one line, naming ``init_from``) if the method cannot warm-start, the directory
    holds no policy, or its policy was trained with another backend or algorithm.

    Only methods with one agent can warm-start (an adversary or POET's pairs have no
    counterpart in a single policy).
    """
    if config.init_from is None:
        raise ValueError("init_from: not set")
    if config.method in ADVERSARIES or config.method == "poet":
        raise ValueError(f"init_from: {config.method} cannot start from a single policy")
    source = Path(config.init_from)
    policy = source / POLICY_FILE
    if not policy.exists():
        raise ValueError(f"init_from: no {POLICY_FILE} in {source}")
    try:
        trained = zip_identity(policy)
    except ValueError as error:
        raise ValueError(f"init_from: {error}") from None
    wanted = (config.agent.backend, config.agent.algorithm)
    if trained != wanted:
        raise ValueError(
            f"init_from: {policy} holds a {' '.join(trained)} policy; this run trains "
            f"{' '.join(wanted)} (set agent.backend and agent.algorithm to match)"
        )
    return source


def warm_start_checkpoint(config: RunConfig, directory: Path) -> bool:
    """Epoch 0 of a warm-started run: the policy (networks, optimisers, step counter) of
    `warm_start_source`, and its replay buffer when the source kept one. Returns whether it
    did."""
    source = warm_start_source(config)
    model = load_agent(config.agent, source)
    buffer = source / f"{POLICY}{BUFFER_SUFFIX}"
    if buffer.exists():
        model.load_replay_buffer(buffer)
    save_checkpoint(model, directory, with_buffer=True)
    return buffer.exists()


def learn_steps(
    model: OffPolicyAlgorithm, steps: int, seed: int, progress: ProgressFn | None
) -> None:
    """Continue training ``model`` for ``steps`` env steps, reseeded first (resume-safe)."""
    model.set_random_seed(seed)
    callback = _Progress(steps, progress) if progress is not None else None
    model.learn(total_timesteps=steps, reset_num_timesteps=False, callback=callback)


def train_epoch(
    config: RunConfig,
    epoch: int,
    schedule: ScenarioSchedule,
    previous: Path,
    output: Path,
    progress: ProgressFn | None = None,
) -> TrainStats:
    """Train ``config.steps_per_epoch`` steps from checkpoint ``previous`` into ``output``.

    Adversarial methods then train their adversary against the new protagonist
    (``adversary.steps_ratio × steps_per_epoch`` steps, on fresh random scenarios).
    """
    if not (previous / POLICY_FILE).exists():
        raise FileNotFoundError(f"no checkpoint in {previous}")
    start = time.perf_counter()
    agent = config.agent
    adversarial = config.method in ADVERSARIES
    env = scheduled_env(config, schedule)
    learner_env: gym.Env = env
    if adversarial:
        frozen = SB3Policy(load_agent(agent, previous, name=ADVERSARY))
        learner_env = AgainstAdversary(env, _game(config, env, epoch), frozen)
    vec = DummyVecEnv([lambda: learner_env])
    cls = _agent_class(config)
    model = load_agent(agent, previous, vec, with_buffer=True, cls=cls)
    learn_steps(model, config.steps_per_epoch, agent_seed(config.seed, epoch), progress)
    save_checkpoint(model, output, with_buffer=True)
    vec.close()
    adversary_steps = 0
    if adversarial:
        adversary_steps = max(1, round(config.adversary.steps_ratio * config.steps_per_epoch))
        adv_base = scheduled_env(config, _adversary_schedule(config, epoch))
        adv_env = AsAdversary(adv_base, _game(config, adv_base, epoch), SB3Policy(model))
        adv_vec = DummyVecEnv([lambda: adv_env])
        adversary = load_agent(agent, previous, adv_vec, with_buffer=True, name=ADVERSARY, cls=cls)
        learn_steps(adversary, adversary_steps, agent_seed(config.seed, epoch) + 1, None)
        save_checkpoint(adversary, output, with_buffer=True, name=ADVERSARY)
        adv_vec.close()
    return TrainStats(
        steps=config.steps_per_epoch,
        episodes=env.episodes,
        failures=env.failures,
        mean_reward=float(np.mean(env.returns)) if env.returns else None,
        mean_genetic_distance=env.mean_genetic_distance,
        curriculum_coverage=env.coverage,
        random_episodes=env.random_episodes,
        total_steps=int(model.num_timesteps),
        adversary_steps=adversary_steps,
        seconds=time.perf_counter() - start,
    )
