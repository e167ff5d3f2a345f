"""The base RL agent (SAC or TD3, on the run's backend: `gc_lib.rl.backends`) and its checkpoints.

A checkpoint is a directory holding ``policy.zip`` (networks AND optimiser states: SB3 saves
both) and ``policy.buffer.pkl`` (SB3 leaves the buffer out of ``model.save``; off-policy
training must get it back to continue); adversarial methods add ``adversary.zip`` and
``adversary.buffer.pkl``. Both files are written durably under a temporary name and renamed
into place (`gc_lib.system.durable`), so a checkpoint directory never holds a half-written file.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.vec_env import VecEnv

from gc_lib.rl.backends import ALGORITHM_NAMES, BACKENDS, backend, zip_identity
from gc_lib.rl.checkpoint_files import BUFFER_SUFFIX, POLICY
from gc_lib.system.durable import replacing
from schemas.config import AgentConfig


def make_agent(
    config: AgentConfig,
    env: VecEnv,
    seed: int,
    policy_kwargs: dict | None = None,
    cls: type[OffPolicyAlgorithm] | None = None,
) -> OffPolicyAlgorithm:
    """A fresh agent with the configured hyper-parameters (Adam, ReLU MLPs, on CPU), on the
    configured backend.

    ``cls`` replaces SAC / TD3 by a subclass (RARARL's risk-sensitive agents, SB3 only).

    Args:
        config: the agent's hyper-parameters, backend and algorithm.
        env: the vectorised environment it trains on.
        seed: its random seed.
        policy_kwargs: added to the policy's keyword arguments (``net_arch`` and ``activation_fn``
            come from ``config``; None: nothing added).
        cls: a subclass of the configured algorithm (None: SAC / TD3 of the backend).
    """
    chosen = backend(config.backend)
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
            "activation_fn": chosen.activation,
            **(policy_kwargs or {}),
        },
        "seed": seed,
        "device": "cpu",
        "verbose": 0,
    }
    algorithm = cls or chosen.algorithm(config.algorithm)
    if config.algorithm == "sac":
        return _quiet(algorithm("MlpPolicy", env, ent_coef=config.ent_coef, **common))
    n_actions = int(np.prod(env.action_space.shape))
    noise = NormalActionNoise(np.zeros(n_actions), config.action_noise_std * np.ones(n_actions))
    return _quiet(algorithm("MlpPolicy", env, action_noise=noise, **common))


def _quiet(model: OffPolicyAlgorithm) -> OffPolicyAlgorithm:
    """``model`` with a logger of no outputs. An agent here logs nothing through SB3 (verbose
    0), yet SB3's default logger makes a folder in the temporary directory at every ``learn``
    (``SB3-<time>``: one per epoch of every run); this one makes none. Checkpoints do not hold
    a logger, so a loaded agent gets it again."""
    model.set_logger(Logger(folder=None, output_formats=[]))
    return model


def save_checkpoint(
    model: OffPolicyAlgorithm, directory: Path, *, with_buffer: bool, name: str = POLICY
) -> None:
    """Write ``name``.zip (and ``name``.buffer.pkl) into ``directory`` atomically.

    Args:
        model: the agent to save.
        directory: the checkpoint directory.
        with_buffer: also save its replay buffer.
        name: the agent's file name (``policy``, ``adversary``, a POET pair's agent).
    """
    with replacing(directory / f"{name}.zip") as tmp:
        model.save(tmp)
    if with_buffer:
        with replacing(directory / f"{name}{BUFFER_SUFFIX}") as tmp:
            model.save_replay_buffer(tmp)


def load_agent(
    config: AgentConfig,
    directory: Path,
    env: VecEnv | None = None,
    *,
    with_buffer: bool = False,
    name: str = POLICY,
    cls: type[OffPolicyAlgorithm] | None = None,
) -> OffPolicyAlgorithm:
    """Load agent ``name`` of a checkpoint directory (with its replay buffer if asked), on the
    configured backend and algorithm (``cls``: a subclass of it).

    Args:
        config: the run's agent configuration (backend, algorithm).
        directory: the checkpoint directory.
        env: the environment it is loaded on (None: none, for playing it only).
        with_buffer: also load its replay buffer.
        name: the agent's file name (``policy``, ``adversary``, a POET pair's agent).
        cls: a subclass of the configured algorithm to load with (None: SAC / TD3 of the backend).
    """
    loader = cls or backend(config.backend).algorithm(config.algorithm)
    model = _quiet(loader.load(directory / f"{name}.zip", env=env, device="cpu"))
    if with_buffer:
        model.load_replay_buffer(directory / f"{name}{BUFFER_SUFFIX}")
    return model


def load_policy_file(path: Path) -> OffPolicyAlgorithm:
    """Load a policy zip of either backend; the zip says which backend and algorithm wrote it
    (`gc_lib.rl.backends.zip_identity`). ValueError (one line) if it is not a SAC or TD3 policy.

    Args:
        path: a policy zip (``policy.zip``).
    """
    backend_id, algorithm = zip_identity(path)
    try:
        return _quiet(backend(backend_id).algorithm(algorithm).load(path, device="cpu"))
    except Exception as error:  # a garbled file fails anywhere in SB3's loader: one line
        reason = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise ValueError(
            f"{path} is not a loadable {backend_id} {algorithm} policy: {reason}"
        ) from None


__all__ = [
    "ALGORITHM_NAMES",
    "BACKENDS",
    "load_agent",
    "load_policy_file",
    "make_agent",
    "save_checkpoint",
]
