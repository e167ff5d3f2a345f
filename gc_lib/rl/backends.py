"""Training backends: what computes an agent, Stable-Baselines3 (PyTorch) or SBX (JAX).

SBX (``sbx-rl``) is the SB3 team's port of SAC and TD3 to JAX with SB3's API: the same
``learn`` / ``predict`` / ``save`` / replay buffers, its gradient updates jit-compiled, and the
``gradient_steps`` updates of one ``train_freq`` period fused into one compiled call. The rest
of the project talks to an agent only through that shared API, so a backend is just:

- the classes of its algorithms (`Backend.algorithm`), whose ``set_random_seed`` reseeds all
  of the agent's randomness (SB3: torch and NumPy; SBX: also the JAX keys);
- the activation function its networks are built with (``torch.nn.ReLU`` / ``flax.linen.relu``).

A checkpoint zip names the policy class that wrote it, so `zip_identity` tells a policy file's
backend and algorithm without being told.

SBX's classes as this project uses them are in `gc_lib.rl.sbx_agents` (exploration as one
compiled call; checkpoints that plain SBX loads), imported on first use only: importing JAX
costs seconds that an SB3 run need not pay.
"""

from __future__ import annotations

import functools
import json
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

from schemas.config import BackendId

BACKENDS: tuple[str, ...] = ("sb3", "sbx")
ALGORITHM_NAMES: tuple[str, ...] = ("sac", "td3")


@dataclass(frozen=True)
class Backend:
    """One backend's algorithm classes and network activation."""

    id: str
    algorithms: dict[str, type[OffPolicyAlgorithm]]
    activation: Any

    def algorithm(self, name: str) -> type[OffPolicyAlgorithm]:
        """The class of algorithm ``name`` (KeyError for none).

        Args:
            name: ``sac`` or ``td3``.
        """
        return self.algorithms[name]


@functools.cache
def _sb3() -> Backend:
    # here: a run imports only its own backend's library (torch or JAX)
    import torch
    from stable_baselines3 import SAC, TD3

    return Backend("sb3", {"sac": SAC, "td3": TD3}, torch.nn.ReLU)


@functools.cache
def _sbx() -> Backend:
    # here: a run imports only its own backend's library (torch or JAX)
    import flax.linen as nn

    from gc_lib.rl import sbx_agents

    return Backend("sbx", {"sac": sbx_agents.SAC, "td3": sbx_agents.TD3}, nn.relu)


def backend(name: BackendId | str) -> Backend:
    """The backend called ``name`` (``sb3`` or ``sbx``).

    Args:
        name: the backend's id (ValueError for another).
    """
    if name == "sb3":
        return _sb3()
    if name == "sbx":
        return _sbx()
    raise ValueError(f"agent.backend: unknown backend {name!r} (known: {', '.join(BACKENDS)})")


@dataclass(frozen=True)
class PolicyFile:
    """What a policy zip says of the agent in it, read without loading it."""

    backend: str
    algorithm: str
    net_arch: Any
    """``policy_kwargs["net_arch"]`` as saved (a list of layer sizes; None if not saved)."""
    observation_shape: tuple[int, ...] | None
    action_shape: tuple[int, ...] | None


def policy_file(path: Path) -> PolicyFile:
    """The backend, algorithm, network shape and spaces of a policy zip, from the ``data``
    record SB3 and SBX write into it (the policy class, e.g. ``sbx.sac.policies`` ->
    ``("sbx", "sac")``). ValueError (one line) if it is not a SAC or TD3 policy file.

    Args:
        path: a policy zip.
    """
    try:
        with zipfile.ZipFile(path) as archive:
            data = json.loads(archive.read("data"))
        module = str(data["policy_class"]["__module__"])
    except (OSError, KeyError, TypeError, ValueError, zipfile.BadZipFile) as error:
        raise ValueError(f"{path} is not a policy file saved by SB3 or SBX ({error})") from None
    parts = module.split(".")
    package = {"stable_baselines3": "sb3", "sbx": "sbx"}.get(parts[0])
    algorithm = parts[1] if len(parts) > 1 else ""
    if package is None or algorithm not in ALGORITHM_NAMES:
        raise ValueError(f"{path} holds a {module} policy, not SAC or TD3 of SB3 or SBX")
    kwargs = data.get("policy_kwargs")
    return PolicyFile(
        backend=package,
        algorithm=algorithm,
        net_arch=kwargs.get("net_arch") if isinstance(kwargs, dict) else None,
        observation_shape=_shape(data.get("observation_space")),
        action_shape=_shape(data.get("action_space")),
    )


def _shape(space: Any) -> tuple[int, ...] | None:
    """The ``_shape`` SB3 records of a gymnasium space (None: not recorded or not a list)."""
    shape = space.get("_shape") if isinstance(space, dict) else None
    if not isinstance(shape, list) or not all(isinstance(n, int) for n in shape):
        return None
    return tuple(shape)


def zip_identity(path: Path) -> tuple[str, str]:
    """``(backend, algorithm)`` of a policy zip (`policy_file`). ValueError if it is not one.

    Args:
        path: a policy zip.
    """
    info = policy_file(path)
    return info.backend, info.algorithm
