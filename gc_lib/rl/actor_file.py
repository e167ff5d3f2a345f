"""A policy's actor alone: the small file a published run keeps of its final and selected
policies, which plays exactly as the checkpoint it came from.

A checkpoint (``policy.zip``) holds the actor, the critics, their target networks and every
optimiser's state: 2.5-15 MB for the paper's [400, 300] networks, several times its actor.
Evaluation needs the actor only. ``actor.npz`` holds its weights as NumPy arrays, named by
their place in the backend's network (SB3: the torch ``state_dict`` keys; SBX: the flax
parameter paths joined by ``/``), and what network they belong to (backend, algorithm, layer
sizes). `load_actor` builds an agent of that configuration and puts the weights in, so the
deterministic action is computed by the same code as the original's (SBX's jitted actor, SB3's
torch module) from the same weights: bit for bit the same actions, on the machine and library
versions that computed the original (`gc_lib.system.host`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.vec_env import DummyVecEnv

from gc_lib.rl.agents import make_agent
from gc_lib.system.durable import replacing
from schemas.config import AgentConfig

_META = "__actor__"


def actor_weights(model: OffPolicyAlgorithm) -> dict[str, np.ndarray]:
    """The actor's weights by name (see the module docstring for the names).

    Args:
        model: an SB3 or SBX agent.
    """
    policy = model.policy
    if hasattr(policy, "actor_state"):  # SBX: a flax TrainState
        return _flatten(policy.actor_state.params)
    return {key: value.detach().cpu().numpy() for key, value in policy.actor.state_dict().items()}


def _flatten(node: Any, prefix: str = "") -> dict[str, np.ndarray]:
    """A flax parameter tree as ``{"params/Dense_0/kernel": array, ...}``."""
    if not hasattr(node, "items"):
        return {prefix: np.asarray(node)}
    flat: dict[str, np.ndarray] = {}
    for key, child in node.items():
        flat.update(_flatten(child, f"{prefix}/{key}" if prefix else str(key)))
    return flat


def save_actor(model: OffPolicyAlgorithm, config: AgentConfig, path: Path) -> None:
    """Write ``model``'s actor into ``path`` (``actor.npz``) atomically.

    Args:
        model: the agent whose actor is written.
        config: the agent's configuration (its backend, algorithm and layer sizes are recorded).
        path: the file to write (``actor.npz``).
    """
    meta = json.dumps(
        {
            "backend": config.backend,
            "algorithm": config.algorithm,
            "net_arch": list(config.net_arch),
        }
    )
    with replacing(path) as tmp, open(tmp, "wb") as handle:
        np.savez(handle, **{_META: np.array(meta)}, **actor_weights(model))


def read_actor(path: Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """(what network, its weights) of an actor file; ValueError (one line) if it is none.

    Args:
        path: an actor file (`save_actor`).
    """
    try:
        with np.load(path, allow_pickle=False) as archive:
            meta = json.loads(str(archive[_META]))
            weights = {name: archive[name] for name in archive.files if name != _META}
    except (OSError, KeyError, ValueError, json.JSONDecodeError) as error:
        raise ValueError(f"{path} is not an actor file ({error})") from None
    return meta, weights


def load_actor(config: AgentConfig, path: Path, env: Any) -> OffPolicyAlgorithm:
    """An agent of ``config`` on ``env`` whose actor is the one in ``path``: ValueError (one
    line) if the file is not an actor of that backend, algorithm and network.

    Args:
        config: the run's agent configuration (backend, algorithm, layer sizes).
        path: an actor file (`save_actor`).
        env: an environment with the run's spaces, for the agent to be built on.
    """
    meta, weights = read_actor(path)
    wanted = {"backend": config.backend, "algorithm": config.algorithm}
    if {k: meta.get(k) for k in wanted} != wanted or meta.get("net_arch") != config.net_arch:
        raise ValueError(
            f"{path} holds a {meta.get('backend')} {meta.get('algorithm')} actor of "
            f"{meta.get('net_arch')}; the run's agent is {config.backend} {config.algorithm} "
            f"of {list(config.net_arch)}"
        )
    small = config.model_copy(update={"buffer_size": 1})  # no replay buffer to speak of
    model = make_agent(small, DummyVecEnv([lambda: env]), seed=0)
    policy = model.policy
    if hasattr(policy, "actor_state"):
        params = _nested(weights)
        same = set(_flatten(policy.actor_state.params)) == set(weights)
        if not same:
            raise ValueError(f"{path}: its weights do not fit the {config.backend} actor")
        policy.actor_state = policy.actor_state.replace(params=params)
    else:
        state = {name: torch.as_tensor(value) for name, value in weights.items()}
        try:
            policy.actor.load_state_dict(state)
        except RuntimeError as error:
            first = str(error).splitlines()[0]
            raise ValueError(f"{path}: its weights do not fit the sb3 actor ({first})") from None
    return model


def _nested(flat: dict[str, np.ndarray]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name, value in flat.items():
        node = out
        *parents, leaf = name.split("/")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = value
    return out
