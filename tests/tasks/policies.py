"""Registered policies whose behaviour is known without training, for the registry's and the
gate's tests."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import torch
from stable_baselines3.common.vec_env import DummyVecEnv

from gc_lib.benchmarks import make_env
from gc_lib.results.run_store import RunStore
from gc_lib.rl.agents import make_agent, save_checkpoint
from schemas.config import RunConfig
from tasks import registry, tracking

HOPPER_OBS = np.zeros((2, 11), dtype=np.float32)
"""An input example for a Hopper policy's registration."""


def constant_td3(action: float, run_dir: Path, config: RunConfig) -> tuple[str, Path]:
    """An MLflow run and a saved Hopper policy (SB3 TD3) that always applies ``action`` to
    every joint: its run id and policy file.

    Args:
        action: the torque on every joint, in (-1, 1) (clipped to ±0.999).
        run_dir: the run directory to save its epoch-0 checkpoint in.
        config: a Hopper config with ``agent.backend`` sb3.
    """
    model = make_agent(config.agent, DummyVecEnv([lambda: make_env("hopper")]), seed=0)
    last = [m for m in model.actor.mu if isinstance(m, torch.nn.Linear)][-1]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.fill_(math.atanh(np.clip(action, -0.999, 0.999)))
    directory = RunStore(run_dir).epoch_dir(0)
    save_checkpoint(model, directory, with_buffer=False)
    run_id = tracking.start_run(config, run_dir, ["test"], ["test host"])
    return run_id, directory / "policy.zip"


def registered_constant_td3(action: float, run_dir: Path, config: RunConfig) -> tuple[str, str]:
    """`constant_td3`, registered as its epoch 0: its run id and model version."""
    run_id, policy = constant_td3(action, run_dir, config)
    uri = registry.log_policy_model(run_id, policy, config, HOPPER_OBS, epoch=0)
    return run_id, uri.rsplit("/", 1)[1]
