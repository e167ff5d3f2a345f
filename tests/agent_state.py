"""What tests compare of an agent, whatever its backend: its weights and its optimiser's step."""

from __future__ import annotations

from typing import Any

import jax
import numpy as np

BACKENDS = ("sb3", "sbx")


def weights(model: Any) -> dict[str, np.ndarray]:
    """Every network weight (actor, critics, their targets) by name, as NumPy arrays."""
    policy = model.policy
    if hasattr(policy, "actor_state"):  # SBX: flax train states
        states = {
            "actor": policy.actor_state.params,
            "critic": policy.qf_state.params,
            "critic_target": policy.qf_state.target_params,
        }
        leaves, _ = jax.tree_util.tree_flatten_with_path(states)
        return {jax.tree_util.keystr(path): np.asarray(leaf) for path, leaf in leaves}
    return {k: v.detach().cpu().numpy() for k, v in policy.state_dict().items()}


def same_weights(a: Any, b: Any) -> bool:
    wa, wb = weights(a), weights(b)
    return wa.keys() == wb.keys() and all(np.array_equal(wa[k], wb[k]) for k in wa)


def optimiser_steps(model: Any) -> int:
    """Adam's step counter of the actor's optimiser."""
    policy = model.policy
    if hasattr(policy, "actor_state"):
        return int(policy.actor_state.opt_state.inner_state[0].count)
    state = model.actor.optimizer.state_dict()["state"]
    return int(next(iter(state.values()))["step"])
