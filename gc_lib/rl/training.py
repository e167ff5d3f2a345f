"""One training epoch of one agent: it continues from the previous epoch's checkpoint on a
schedule of scenarios.

The agent, its optimiser states and its replay buffer carry across epochs through the
checkpoint directories; each epoch's randomness is reseeded from ``(run seed, epoch)``, so an
epoch trains the same whether the run was interrupted before it or not. Methods with more
than one agent build on these pieces (`gc_lib.baselines.adversarial_training`,
`gc_lib.baselines.poet`).
"""

from __future__ import annotations

import functools
import json
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.vec_env import DummyVecEnv

from gc_lib.benchmarks import make_env
from gc_lib.benchmarks.options import env_kwargs, env_kwargs_of_record, env_record
from gc_lib.benchmarks.registry import controller
from gc_lib.genome.seeding import agent_seed, stream
from gc_lib.rl.agents import load_agent, make_agent, save_checkpoint
from gc_lib.rl.backends import policy_file
from gc_lib.rl.checkpoint_files import ADVERSARY, BUFFER_SUFFIX, POLICY, POLICY_FILE
from gc_lib.rl.interface import ProgressFn
from gc_lib.rl.policies import Policy
from gc_lib.rl.recent_replay import recent_replay
from gc_lib.rl.scenarios import ScenarioSampler
from gc_lib.rl.schedules import RandomSchedule, ScenarioSchedule, ScheduledScenarios
from gc_lib.system.host import memory_bytes
from schemas.config import RunConfig
from schemas.results import TrainStats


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
    """The run's training environment, playing ``schedule``'s scenarios.

    Args:
        config: the run's configuration (its benchmark and environment options).
        schedule: gives each episode's genome.
    """
    return ScheduledScenarios(make_env(config.benchmark, **env_kwargs(config)), schedule)


def epoch_zero_env(config: RunConfig) -> ScheduledScenarios:
    """The environment an untrained agent is built on (its spaces; it never steps it).

    Args:
        config: the run's configuration (its benchmark and environment options).
    """
    schedule = RandomSchedule(ScenarioSampler(config.benchmark), np.random.default_rng(0))
    return scheduled_env(config, schedule)


def fresh_agent(
    config: RunConfig,
    env: gym.Env,
    seed: int,
    policy_kwargs: dict[str, Any] | None = None,
    cls: type[OffPolicyAlgorithm] | None = None,
) -> OffPolicyAlgorithm:
    """An untrained agent of the run's configuration on ``env``.

    Args:
        config: the run's configuration (its agent's).
        env: the environment the agent is built on.
        seed: the agent's seed.
        policy_kwargs: added to the policy's keyword arguments (None: nothing added;
            `gc_lib.rl.agents.make_agent`).
        cls: a subclass of the algorithm (RARARL's risk-sensitive agents; None: the configured one).
    """
    return make_agent(config.agent, DummyVecEnv([lambda: env]), seed, policy_kwargs, cls)


def initial_checkpoint(config: RunConfig, directory: Path) -> None:
    """The untrained agent of a run (epoch 0), with an empty replay buffer.

    Args:
        config: the run's configuration.
        directory: the checkpoint directory it is written to (``policy.zip`` and its buffer).
    """
    env = epoch_zero_env(config)
    save_checkpoint(
        fresh_agent(config, env, agent_seed(config.seed, 0)), directory, with_buffer=True
    )
    env.close()


def warm_start_source(config: RunConfig, source: Path) -> Path:
    """``source``, the checkpoint directory a warm-started run starts from, checked against the
    run's config before anything is written: ValueError (one line, naming ``init_from`` and
    both sides) if it holds no policy, or a policy of another backend or algorithm, with other
    layer sizes than ``agent.net_arch``, or for other observation or action shapes than the
    benchmark's. (Whether the method can warm-start at all is the method's to say:
    `gc_lib.methods.registry.check`; where a run directory's checkpoint is, and the benchmark
    its run trained on, `gc_lib.results.policy_source`.)

    Args:
        config: The configuration of the run that is to start from ``source``.
        source: A checkpoint directory (``policy.zip``, with its buffer where kept).
    """
    policy = source / POLICY_FILE
    if not policy.exists():
        raise ValueError(f"init_from: no {POLICY_FILE} in {source}")
    try:
        trained = policy_file(policy)
    except ValueError as error:
        raise ValueError(f"init_from: {error}") from None
    wanted = (config.agent.backend, config.agent.algorithm)
    if (trained.backend, trained.algorithm) != wanted:
        raise ValueError(
            f"init_from: {policy} holds a {trained.backend} {trained.algorithm} policy; this "
            f"run trains {' '.join(wanted)} (set agent.backend and agent.algorithm to match)"
        )
    layers = list(config.agent.net_arch)
    if trained.net_arch is not None and trained.net_arch != layers:
        raise ValueError(
            f"init_from: {policy} holds {trained.net_arch} networks; this run's "
            f"agent.net_arch is {layers} (set agent.net_arch={json.dumps(trained.net_arch)} "
            "to start from it)"
        )
    spaces = space_shapes(config)
    if (trained.observation_shape, trained.action_shape) != spaces:
        raise ValueError(
            f"init_from: {policy} acts on observations of shape {trained.observation_shape} "
            f"with actions of shape {trained.action_shape}; {config.benchmark} has "
            f"{spaces[0]} and {spaces[1]}"
        )
    return source


def space_shapes(config: RunConfig) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """The run's observation and action shapes, from one environment made once per process
    for each benchmark and environment options (the checks before a run all ask).

    Args:
        config: the run's configuration (its benchmark and environment options).
    """
    return _space_shapes(config.benchmark, json.dumps(env_record(config), sort_keys=True))


@functools.cache
def _space_shapes(benchmark: str, options: str) -> tuple[tuple[int, ...], tuple[int, ...]]:
    env = make_env(benchmark, **env_kwargs_of_record(json.loads(options)))
    try:
        return env.observation_space.shape, env.action_space.shape
    finally:
        env.close()


def replay_bytes(config: RunConfig) -> int:
    """The bytes of the replay buffer SB3 (and SBX) allocate for the run's agent: per
    transition, its observation and the next one, its action, and reward, done and timeout
    flags, each float32, times ``agent.buffer_size``.

    Args:
        config: the run's configuration.
    """
    return config.agent.buffer_size * _transition_bytes(config)


def _transition_bytes(config: RunConfig) -> int:
    observation, action = (int(np.prod(shape)) for shape in space_shapes(config))
    return 4 * (2 * observation + action + 3)


def check_memory(config: RunConfig) -> None:
    """ValueError (one line, naming ``agent.buffer_size`` and what fits) if the run's replay
    buffer would take more than the machine's memory: a buffer is allocated at once, so a
    size too large fails with a MemoryError after the run directory is made.

    Args:
        config: the run's configuration.
    """
    needed, available = replay_bytes(config), memory_bytes()
    if needed > available:
        raise ValueError(
            f"agent.buffer_size: {config.agent.buffer_size} transitions of {config.benchmark} "
            f"take {needed / 2**30:.1f} GiB; this machine has {available / 2**30:.1f} GiB "
            f"(at most {available // _transition_bytes(config)} transitions)"
        )


def warm_start_checkpoint(config: RunConfig, source: Path, directory: Path) -> str:
    """Epoch 0 of a warm-started run: the policy (networks, optimisers, step counter) of the
    checkpoint ``source`` with its replay buffer, or, where it kept none (a run keeps its
    newest two epochs' only), a buffer refilled by `refill_buffer` with
    ``agent.learning_starts`` steps of the policy itself on random scenarios of the benchmark.
    Returns what it carried over, for the log.

    Args:
        config: the configuration of the run being warm-started.
        source: the checkpoint directory it starts from (checked by `warm_start_source`).
        directory: the checkpoint directory of its epoch 0.
    """
    warm_start_source(config, source)
    buffer = source / f"{POLICY}{BUFFER_SUFFIX}"
    if buffer.exists():
        model = load_agent(config.agent, source, with_buffer=True)
        carried = "policy, optimisers and replay buffer"
    else:
        # epoch 0's training stream: scenarios no epoch of the run trains on
        schedule = RandomSchedule(ScenarioSampler(config.benchmark), stream(config.seed, "train"))
        env = scheduled_env(config, schedule)
        model = load_agent(config.agent, source, DummyVecEnv([lambda: env]))
        refill_buffer(model, config.agent.learning_starts, agent_seed(config.seed, 0))
        carried = (
            f"policy and optimisers; no replay buffer kept, refilled with "
            f"{config.agent.learning_starts} steps of the policy"
        )
    save_checkpoint(model, directory, with_buffer=True)
    return carried


def refill_buffer(model: OffPolicyAlgorithm, steps: int, seed: int) -> None:
    """Fill the empty replay buffer of a loaded agent with ``steps`` env steps of its own
    (stochastic) policy, without updating it.

    A trained agent's step counter is past ``learning_starts``, so without this its updates
    would start on the first few transitions, which can undo what it learned (measured: a
    LunarLander policy at 3.0 % test failures, continued without its buffer, was at 100 % and
    29.5 % after one epoch in two runs; docs/results/lunar-lander-paired/empty-buffer).

    Args:
        model: the loaded agent, on the environment to play (its buffer empty).
        steps: environment steps to play.
        seed: reseeds the agent first.
    """
    model.set_random_seed(seed)
    learning_starts = model.learning_starts
    stock = model._sample_action

    def own_policy(_: int, action_noise: Any = None, n_envs: int = 1) -> Any:
        return stock(0, action_noise, n_envs)  # past learning_starts: the policy acts

    model.learning_starts = model.num_timesteps + steps  # no update within these steps
    try:
        with _sampling(model, own_policy):
            model.learn(total_timesteps=steps, reset_num_timesteps=False)
    finally:
        model.learning_starts = learning_starts


@contextmanager
def _sampling(model: OffPolicyAlgorithm, sample: Callable[..., Any]) -> Iterator[None]:
    """``sample`` in place of SB3's ``_sample_action`` (how the model picks its actions while
    collecting) for the block, so no checkpoint holds it."""
    model._sample_action = sample  # type: ignore[method-assign]
    try:
        yield
    finally:
        del model._sample_action


def learn_steps(
    model: OffPolicyAlgorithm,
    steps: int,
    seed: int,
    progress: ProgressFn | None,
    warmup: Policy | None = None,
    recent_share: float = 0.0,
) -> None:
    """Continue training ``model`` for ``steps`` env steps, reseeded first (resume-safe).

    ``warmup``: the batch policy whose actions replace SB3's uniform random ones for the steps
    before ``learning_starts`` (``agent.warmup_actions="heuristic"``). It is set on the model
    for this call only, so no checkpoint holds it. ``recent_share``: the share of each
    gradient batch drawn from this call's own transitions (`gc_lib.rl.recent_replay`).

    Args:
        model: the agent, on its training environment.
        steps: environment steps to train.
        seed: reseeds the agent first (`gc_lib.genome.seeding.agent_seed`).
        progress: called with ``(steps done, steps)`` about ten times (None: not called).
        warmup: the batch policy acting before ``learning_starts`` (None: SB3's uniform random
            actions).
        recent_share: the share of each batch from this call's transitions (0: SB3's sampling).
    """
    model.set_random_seed(seed)
    callback = _Progress(steps, progress) if progress is not None else None
    with recent_replay(model, recent_share):
        if warmup is None or model.num_timesteps >= model.learning_starts:
            model.learn(total_timesteps=steps, reset_num_timesteps=False, callback=callback)
        else:
            _learn_after_warmup(model, steps, warmup, callback)


def _learn_after_warmup(
    model: OffPolicyAlgorithm, steps: int, warmup: Policy, callback: BaseCallback | None
) -> None:
    """``model.learn`` with ``warmup``'s actions before ``learning_starts``."""
    stock = model._sample_action

    def sample(learning_starts: int, action_noise: Any = None, n_envs: int = 1) -> Any:
        if model.num_timesteps >= learning_starts:
            return stock(learning_starts, action_noise, n_envs)
        scaled = model.policy.scale_action(np.asarray(warmup(model._last_obs)))
        return model.policy.unscale_action(scaled), scaled

    with _sampling(model, sample):
        model.learn(total_timesteps=steps, reset_num_timesteps=False, callback=callback)


def warmup_policy(config: RunConfig) -> Policy | None:
    """The controller whose actions fill the warm-up steps (None: SB3's random actions).

    Args:
        config: the run's configuration (``agent.warmup_actions`` and the benchmark).
    """
    return controller(config.benchmark) if config.agent.warmup_actions == "heuristic" else None


def train_stats(
    env: ScheduledScenarios, steps: int, total_steps: int, start: float, adversary_steps: int = 0
) -> TrainStats:
    """What an epoch's training on ``env`` did (``start``: its ``time.perf_counter()``).

    Args:
        env: the epoch's training environment.
        steps: the steps the epoch trained.
        total_steps: the agent's step counter after the epoch.
        start: the epoch's start, a ``time.perf_counter()`` reading.
        adversary_steps: the steps an adversary trained this epoch (0: none).
    """
    return TrainStats(
        steps=steps,
        episodes=env.episodes,
        failures=env.failures,
        mean_reward=float(np.mean(env.returns)) if env.returns else None,
        mean_genetic_distance=env.mean_genetic_distance,
        curriculum_coverage=env.coverage,
        random_episodes=env.random_episodes,
        total_steps=total_steps,
        adversary_steps=adversary_steps,
        seconds=time.perf_counter() - start,
    )


def require_checkpoint(directory: Path) -> None:
    """FileNotFoundError unless ``directory`` holds a checkpoint (its ``policy.zip``).

    Args:
        directory: a checkpoint directory.
    """
    if not (directory / POLICY_FILE).exists():
        raise FileNotFoundError(f"no checkpoint in {directory}")


def continue_agent(
    config: RunConfig,
    env: gym.Env,
    previous: Path,
    output: Path,
    steps: int,
    seed: int,
    progress: ProgressFn | None = None,
    *,
    name: str = POLICY,
    save_as: str | None = None,
    cls: type[OffPolicyAlgorithm] | None = None,
) -> OffPolicyAlgorithm:
    """The one training start of every method's epoch: agent ``name`` of checkpoint
    ``previous``, with its replay buffer, trained ``steps`` steps on ``env`` (`learn_steps`)
    and saved into ``output`` (as ``save_as``, default ``name``); the trained agent.

    The per-epoch training settings come from ``config`` here, for every method alike: the
    warm-up actions (``agent.warmup_actions``: the benchmark's hand-written controller, for a
    protagonist; an adversary acts in its own action space and explores uniformly) and the
    share of each batch drawn from the epoch's own transitions (``agent.recent_replay_share``).

    Args:
        config: The run's configuration.
        env: The environment the agent plays this epoch (its scenario schedule applied).
        previous: The checkpoint directory to continue from.
        output: The checkpoint directory the trained agent is written to.
        steps: Environment steps to train.
        seed: The epoch's seed for the agent (`gc_lib.genome.seeding.agent_seed`).
        progress: Called with ``(steps done, steps)`` about ten times.
        name: The agent to load (``policy``, ``adversary``, a POET pair's agent).
        save_as: The name it is saved under (default: ``name``).
        cls: A subclass of the algorithm to load with (RARARL's risk-sensitive agents).
    """
    vec = DummyVecEnv([lambda: env])
    model = load_agent(config.agent, previous, vec, with_buffer=True, name=name, cls=cls)
    warmup = None if name == ADVERSARY else warmup_policy(config)
    learn_steps(model, steps, seed, progress, warmup, config.agent.recent_replay_share)
    save_checkpoint(model, output, with_buffer=True, name=save_as or name)
    vec.close()
    return model


def train_epoch(
    config: RunConfig,
    epoch: int,
    schedule: ScenarioSchedule,
    previous: Path,
    output: Path,
    progress: ProgressFn | None = None,
) -> TrainStats:
    """Train ``config.steps_per_epoch`` steps from checkpoint ``previous`` into ``output``.

    Args:
        config: the run's configuration.
        epoch: the epoch (its agent seed, `gc_lib.genome.seeding.agent_seed`).
        schedule: gives each training episode's genome.
        previous: the checkpoint directory to continue from.
        output: the checkpoint directory the trained agent is written to.
        progress: called with ``(steps done, steps)`` about ten times (None: not called).
    """
    require_checkpoint(previous)
    start = time.perf_counter()
    env = scheduled_env(config, schedule)
    seed = agent_seed(config.seed, epoch)
    model = continue_agent(config, env, previous, output, config.steps_per_epoch, seed, progress)
    return train_stats(env, config.steps_per_epoch, int(model.num_timesteps), start)
