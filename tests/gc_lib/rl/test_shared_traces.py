"""SBX agents built alike share their traced functions; results stay those of a fresh trace."""

from __future__ import annotations

import collections
from pathlib import Path

import cloudpickle
import jax
import jax.monitoring
import pytest
from stable_baselines3.common.env_util import make_vec_env

from gc_lib.rl.agents import load_agent, make_agent, save_checkpoint
from gc_lib.rl.shared_traces import fingerprint
from schemas.config import AgentConfig
from tests.agent_state import same_weights

_EVENTS: collections.Counter[str] = collections.Counter()
jax.monitoring.register_event_duration_secs_listener(
    lambda name, seconds, **kwargs: _EVENTS.update([name])
)
TRACE = "/jax/core/compile/jaxpr_trace_duration"


def _scaled(factor: float):
    def scale(x):
        return x * factor

    return scale


def test_fingerprints_equal_what_computes_the_same_and_only_that() -> None:
    assert fingerprint(_scaled(0.5)) == fingerprint(_scaled(0.5))
    assert fingerprint(_scaled(0.5)) != fingerprint(_scaled(0.25))
    assert fingerprint(_scaled(1)) != fingerprint(_scaled(1.0))  # int and float differ
    # a cloudpickled closure (as a checkpoint's optimiser comes back) equals the original
    copy = cloudpickle.loads(cloudpickle.dumps(_scaled(0.5)))
    assert copy is not _scaled(0.5) and fingerprint(copy) == fingerprint(_scaled(0.5))
    # what it cannot look into counts by identity
    first, second = object(), object()
    assert fingerprint([first]) == fingerprint([first]) != fingerprint([second])
    looped: list = []
    looped.append(looped)
    assert fingerprint(looped) == fingerprint(looped)  # a cycle ends


def _config(**changes) -> AgentConfig:
    values = {"algorithm": "sac", "backend": "sbx", "net_arch": [7, 5], "learning_rate": 1e-3}
    values |= {"gamma": 0.99, "batch_size": 16, "buffer_size": 1000, "learning_starts": 40}
    return AgentConfig(**{**values, **changes})


def _agent(tmp_path: Path, seed: int, **changes) -> object:
    env = make_vec_env("Pendulum-v1", n_envs=1, seed=seed)
    return make_agent(_config(**changes), env, seed)


def test_an_agent_built_alike_is_not_traced_again_and_learns_what_a_fresh_trace_learns(
    tmp_path: Path,
) -> None:
    # net_arch [7, 5]: no other test builds it, so the first agent here traces afresh
    fresh = _agent(tmp_path, seed=5)
    _EVENTS.clear()
    fresh.learn(120)
    assert _EVENTS[TRACE] > 0
    again = _agent(tmp_path, seed=5)
    for name in ("actor_state", "qf_state"):
        mine, theirs = getattr(again.policy, name), getattr(fresh.policy, name)
        assert mine.tx is theirs.tx and mine.apply_fn is theirs.apply_fn
    _EVENTS.clear()
    again.learn(120)
    assert _EVENTS[TRACE] == 0
    assert same_weights(again, fresh)  # the reused program computes what a new trace did
    # a loaded checkpoint (its optimiser cloudpickled) shares them too
    save_checkpoint(again, tmp_path, with_buffer=False)
    loaded = load_agent(_config(), tmp_path)
    assert loaded.policy.actor_state.tx is fresh.policy.actor_state.tx
    assert loaded.ent_coef_state.tx is fresh.ent_coef_state.tx


@pytest.mark.parametrize(
    ("change", "unshared"),
    [
        ({"net_arch": [7, 6]}, "apply_fn"),  # another network
        ({"learning_rate": 5e-4}, "tx"),  # the entropy's Adam holds its learning rate
    ],
)
def test_agents_built_otherwise_keep_their_own(tmp_path: Path, change: dict, unshared: str):
    one, other = _agent(tmp_path, seed=1), _agent(tmp_path, seed=1, **change)
    state = "actor_state" if unshared == "apply_fn" else "ent_coef_state"
    owner_one = one.policy if state == "actor_state" else one
    owner_other = other.policy if state == "actor_state" else other
    assert getattr(getattr(owner_one, state), unshared) is not getattr(
        getattr(owner_other, state), unshared
    )
