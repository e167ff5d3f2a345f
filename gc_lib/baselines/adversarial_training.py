"""How the adversarial methods train (`gc_lib.baselines.adversarial` has the game itself).

Epoch 0 holds two untrained agents: the protagonist (``policy``) and the adversary
(``adversary``), RARARL's as risk-sensitive critic ensembles (`gc_lib.baselines.risk`, SB3
only). Each epoch the protagonist trains ``steps_per_epoch`` steps against the frozen
adversary of the previous epoch, then the adversary ``steps_ratio × steps_per_epoch`` steps
(on fresh random scenarios) against the new, frozen protagonist. Both keep their optimisers
and replay buffers across epochs.
"""

from __future__ import annotations

import time
from pathlib import Path

import gymnasium as gym
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

from gc_lib.baselines.adversarial import (
    AdversaryGame,
    AdversarySpec,
    AgainstAdversary,
    AsAdversary,
    adversary_alpha,
)
from gc_lib.baselines.risk import RISK_ALGORITHMS
from gc_lib.genome.seeding import agent_seed, stream
from gc_lib.rl.agents import load_agent, save_checkpoint
from gc_lib.rl.checkpoint_files import ADVERSARY
from gc_lib.rl.interface import ProgressFn
from gc_lib.rl.policies import SB3Policy
from gc_lib.rl.scenarios import ScenarioSampler
from gc_lib.rl.schedules import RandomSchedule, ScenarioSchedule
from gc_lib.rl.training import (
    continue_agent,
    epoch_zero_env,
    fresh_agent,
    require_checkpoint,
    scheduled_env,
    train_stats,
)
from schemas.config import RunConfig
from schemas.results import TrainStats


def _game(spec: AdversarySpec, config: RunConfig, env: gym.Env, epoch: int) -> AdversaryGame:
    return AdversaryGame(
        env,
        spec.kind,
        adversary_alpha(spec, config),
        stream(config.seed, "game", epoch),
        turn_interval=config.adversary.turn_interval,
    )


def _agent_class(spec: AdversarySpec, config: RunConfig) -> type[OffPolicyAlgorithm] | None:
    """RARARL's risk-sensitive class for the run's algorithm, else None (plain SAC / TD3)."""
    return RISK_ALGORITHMS[config.agent.algorithm] if spec.risk else None


def _fresh_player(
    spec: AdversarySpec, config: RunConfig, env: gym.Env, seed: int, risk_sign: float
) -> OffPolicyAlgorithm:
    cls = _agent_class(spec, config)
    kwargs = {"n_critics": config.adversary.ensemble_size} if cls is not None else None
    model = fresh_agent(config, env, seed, kwargs, cls)
    if cls is not None:
        model.configure_risk(risk_sign, config.adversary.risk_weight)  # type: ignore[attr-defined]
    return model


def initial_players(spec: AdversarySpec, config: RunConfig, directory: Path) -> None:
    """Epoch 0: the untrained protagonist and adversary, with empty replay buffers.

    Args:
        spec: the method's adversary.
        config: the run's configuration.
        directory: epoch 0's checkpoint directory.
    """
    env = epoch_zero_env(config)
    seed = agent_seed(config.seed, 0)
    model = _fresh_player(spec, config, env, seed, risk_sign=-1.0)
    save_checkpoint(model, directory, with_buffer=True)
    adversary_env = AsAdversary(env, _game(spec, config, env, 0), SB3Policy(model))
    adversary = _fresh_player(spec, config, adversary_env, seed + 1, risk_sign=1.0)
    save_checkpoint(adversary, directory, with_buffer=True, name=ADVERSARY)
    env.close()


def train_players(
    spec: AdversarySpec,
    config: RunConfig,
    epoch: int,
    schedule: ScenarioSchedule,
    previous: Path,
    output: Path,
    progress: ProgressFn | None = None,
) -> TrainStats:
    """The protagonist against the frozen adversary, then the adversary against it.

    Args:
        spec: the method's adversary.
        config: the run's configuration.
        epoch: the epoch (its seeds).
        schedule: gives each of the protagonist's training episodes its genome.
        previous: the checkpoint directory both players continue from.
        output: the checkpoint directory both are written to.
        progress: the protagonist's training progress (`gc_lib.rl.training.continue_agent`; None:
            not reported).
    """
    require_checkpoint(previous)
    start = time.perf_counter()
    cls, seed = _agent_class(spec, config), agent_seed(config.seed, epoch)
    env = scheduled_env(config, schedule)
    frozen = SB3Policy(load_agent(config.agent, previous, name=ADVERSARY))
    learner_env = AgainstAdversary(env, _game(spec, config, env, epoch), frozen)
    model = continue_agent(
        config, learner_env, previous, output, config.steps_per_epoch, seed, progress, cls=cls
    )
    adversary_steps = max(1, round(config.adversary.steps_ratio * config.steps_per_epoch))
    fresh = RandomSchedule(
        ScenarioSampler(config.benchmark), stream(config.seed, "adversary", epoch)
    )
    adv_base = scheduled_env(config, fresh)
    adv_env = AsAdversary(adv_base, _game(spec, config, adv_base, epoch), SB3Policy(model))
    continue_agent(
        config, adv_env, previous, output, adversary_steps, seed + 1, name=ADVERSARY, cls=cls
    )
    return train_stats(
        env, config.steps_per_epoch, int(model.num_timesteps), start, adversary_steps
    )
