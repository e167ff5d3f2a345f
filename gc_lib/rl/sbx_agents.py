"""SBX's SAC and TD3 as this project trains them (imported by `gc_lib.rl.backends` on first use).

Three changes to SBX's classes, none to what they learn:

- SAC's stochastic ``predict`` (exploration while training, the learnability probe) is one
  compiled call that splits the policy's key and samples the squashed Gaussian, instead of
  SBX's key split outside the jit plus a second dispatch: the same distribution, less Python.
- ``set_random_seed`` also reseeds the policy's own JAX key (SBX reseeds only the
  algorithm's), so an epoch reseeded from ``(run seed, epoch)`` draws its exploration noise
  the same whether the run was resumed or not.
- An agent made or loaded shares the static fields of its train states with the first
  equivalent agent of the process (`gc_lib.rl.shared_traces`), so it reuses that agent's
  traced update and policy functions instead of tracing them again.

Only the algorithm classes are subclassed. A checkpoint records the policy's class, which stays
SBX's, so a checkpoint written here loads with plain ``sbx.SAC.load`` (the registered MLflow
model does exactly that).

Compiled functions are kept in JAX's persistent compilation cache (``~/.cache/gcurriculum/jax``
unless ``JAX_COMPILATION_CACHE_DIR`` names another), so every process after the first skips
the seconds of compiling the same update and policy functions.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import jax
import numpy as np
import sbx

from gc_lib.rl.shared_traces import share_traces

if not os.environ.get("JAX_COMPILATION_CACHE_DIR"):
    jax.config.update(
        "jax_compilation_cache_dir", str(Path.home() / ".cache" / "gcurriculum" / "jax")
    )
jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.1)


@jax.jit
def _explore(actor_state: Any, observations: jax.Array, key: jax.Array) -> tuple[Any, Any]:
    key, noise_key = jax.random.split(key)
    dist = actor_state.apply_fn(actor_state.params, observations)
    return dist.sample(seed=noise_key), key


def _reseed_policy(model: Any, seed: int | None) -> None:
    if seed is not None and getattr(model, "policy", None) is not None:
        model.policy.key = model.policy.noise_key = jax.random.PRNGKey(seed + 1)


class SAC(sbx.SAC):
    """SBX's SAC with exploration as one compiled call."""

    def _setup_model(self) -> None:
        super()._setup_model()
        share_traces(self)

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, Any]:
        """SBX's ``predict``; the stochastic action of a plain observation (no gSDE) in one compiled
        call.

        Args:
            observation: one observation or a batch of them.
            state: passed through (no recurrent policies here).
            episode_start: passed to SBX's ``predict`` where it acts.
            deterministic: the deterministic action (SBX's own ``predict``).
        """
        if deterministic or self.use_sde or isinstance(observation, dict):
            return super().predict(observation, state, episode_start, deterministic)
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.shape == self.observation_space.shape
        batch = obs.reshape((-1, *self.observation_space.shape))
        actions, self.policy.key = _explore(self.policy.actor_state, batch, self.policy.key)
        actions = self.policy.unscale_action(np.clip(np.asarray(actions), -1.0, 1.0))
        return (actions[0] if single else actions), state

    def set_random_seed(self, seed: int | None = None) -> None:
        """SBX's ``set_random_seed``, and the policy's JAX keys from ``seed + 1``.

        Args:
            seed: the seed (None: SBX's behaviour, the policy's keys unchanged).
        """
        super().set_random_seed(seed)
        _reseed_policy(self, seed)


class TD3(sbx.TD3):
    """SBX's TD3, its policy's key reseeded with the algorithm's."""

    def _setup_model(self) -> None:
        super()._setup_model()
        share_traces(self)

    def set_random_seed(self, seed: int | None = None) -> None:
        """SBX's ``set_random_seed``, and the policy's JAX keys from ``seed + 1``.

        Args:
            seed: the seed (None: SBX's behaviour, the policy's keys unchanged).
        """
        super().set_random_seed(seed)
        _reseed_policy(self, seed)
