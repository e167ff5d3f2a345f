"""The base RL agent (SB3 SAC or TD3) and its checkpoints.

A checkpoint is a directory holding ``policy.zip`` (networks AND optimiser states: SB3 saves
both) and ``policy.buffer.pkl`` (SB3 leaves the buffer out of ``model.save``; off-policy
training must get it back to continue); adversarial methods add ``adversary.zip`` and
``adversary.buffer.pkl``. Both files are written durably under a temporary name and renamed
into place (`gc_lib.durable`), so a checkpoint directory never holds a half-written file.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from stable_baselines3 import SAC, TD3
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.vec_env import VecEnv

from gc_lib.durable import replacing
from schemas.config import AgentConfig

POLICY = "policy"
"""Checkpoint name of the protagonist (the agent being made robust)."""
ADVERSARY = "adversary"
"""Checkpoint name of the adversary of the adversarial methods."""
POLICY_FILE = f"{POLICY}.zip"
BUFFER_SUFFIX = ".buffer.pkl"
ALGORITHMS: dict[str, type[OffPolicyAlgorithm]] = {"sac": SAC, "td3": TD3}


def make_agent(
    config: AgentConfig,
    env: VecEnv,
    seed: int,
    policy_kwargs: dict | None = None,
    cls: type[OffPolicyAlgorithm] | None = None,
) -> OffPolicyAlgorithm:
    """A fresh agent with the configured hyper-parameters (Adam, ReLU MLPs, on CPU).

    ``cls`` replaces SAC / TD3 by a subclass (RARARL's risk-sensitive agents).
    """
    common = {
        "learning_rate": config.learning_rate,
        "buffer_size": config.buffer_size,
        "learning_starts": config.learning_starts,
        "batch_size": config.batch_size,
        "tau": config.tau,
        "gamma": config.gamma,
        "train_freq": config.train_freq,
        "gradient_steps": config.gradient_steps,
        "policy_kwargs": {
            "net_arch": list(config.net_arch),
            "activation_fn": torch.nn.ReLU,
            **(policy_kwargs or {}),
        },
        "seed": seed,
        "device": "cpu",
        "verbose": 0,
    }
    if config.algorithm == "sac":
        return (cls or SAC)("MlpPolicy", env, ent_coef=config.ent_coef, **common)
    n_actions = int(np.prod(env.action_space.shape))
    noise = NormalActionNoise(np.zeros(n_actions), config.action_noise_std * np.ones(n_actions))
    return (cls or TD3)("MlpPolicy", env, action_noise=noise, **common)


def save_checkpoint(
    model: OffPolicyAlgorithm, directory: Path, *, with_buffer: bool, name: str = POLICY
) -> None:
    """Write ``name``.zip (and ``name``.buffer.pkl) into ``directory`` atomically."""
    with replacing(directory / f"{name}.zip") as tmp:
        model.save(tmp)
    if with_buffer:
        with replacing(directory / f"{name}{BUFFER_SUFFIX}") as tmp:
            model.save_replay_buffer(tmp)


def load_agent(
    algorithm: str,
    directory: Path,
    env: VecEnv | None = None,
    *,
    with_buffer: bool = False,
    name: str = POLICY,
    cls: type[OffPolicyAlgorithm] | None = None,
) -> OffPolicyAlgorithm:
    """Load agent ``name`` of a checkpoint directory (with its replay buffer if asked)."""
    loader = cls or ALGORITHMS[algorithm]
    model = loader.load(directory / f"{name}.zip", env=env, device="cpu")
    if with_buffer:
        model.load_replay_buffer(directory / f"{name}{BUFFER_SUFFIX}")
    return model


def load_policy_file(path: Path, algorithm: str | None = None) -> OffPolicyAlgorithm:
    """Load a policy zip written by SB3, trying SAC then TD3 when the algorithm is unknown."""
    candidates = [algorithm] if algorithm else list(ALGORITHMS)
    last_error: Exception | None = None
    for name in candidates:
        try:
            return ALGORITHMS[name].load(path, device="cpu")
        except (KeyError, ValueError, RuntimeError, AttributeError) as error:
            last_error = error
    raise ValueError(f"{path} is not a SAC or TD3 policy file: {last_error}")
