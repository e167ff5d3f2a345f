"""An actor file plays exactly as the policy it was taken from, on either backend and
algorithm, at a fraction of the checkpoint's size (`gc_lib.rl.actor_file`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv

from gc_lib.benchmarks import make_env
from gc_lib.rl.actor_file import load_actor, save_actor
from gc_lib.rl.agents import make_agent, save_checkpoint
from gc_lib.rl.policies import POLICY_ROWS, SB3Policy
from schemas.presets import build_config


@pytest.mark.parametrize("algorithm", ["sac", "td3"])
@pytest.mark.parametrize("backend", ["sbx", "sb3"])
def test_the_actor_alone_gives_the_policys_actions_bit_for_bit(
    tmp_path: Path, backend: str, algorithm: str
) -> None:
    overrides = {"agent.backend": backend, "agent.algorithm": algorithm}
    config = build_config("lunar-lander", "smoke", overrides=overrides).agent
    model = make_agent(config, DummyVecEnv([lambda: make_env("lunar-lander")]), seed=5)
    save_actor(model, config, tmp_path / "actor.npz")
    loaded = load_actor(config, tmp_path / "actor.npz", make_env("lunar-lander"))
    observations = np.random.default_rng(1).normal(size=(POLICY_ROWS, 8)).astype(np.float32)
    original, again = SB3Policy(model)(observations), SB3Policy(loaded)(observations)
    assert np.array_equal(original, again)
    untrained = make_agent(config, DummyVecEnv([lambda: make_env("lunar-lander")]), seed=0)
    assert not np.array_equal(SB3Policy(untrained)(observations), original)  # weights moved
    save_checkpoint(model, tmp_path, with_buffer=False)
    assert (tmp_path / "actor.npz").stat().st_size < (tmp_path / "policy.zip").stat().st_size / 2


def test_an_actor_of_another_network_is_refused_in_one_line(tmp_path: Path) -> None:
    config = build_config("lunar-lander", "smoke").agent
    model = make_agent(config, DummyVecEnv([lambda: make_env("lunar-lander")]), seed=0)
    save_actor(model, config, tmp_path / "actor.npz")
    wider = config.model_copy(update={"net_arch": [32, 32]})
    with pytest.raises(
        ValueError,
        match=r"actor.npz holds a sbx sac actor of \[16, 16\]; the run's agent is sbx sac of "
        r"\[32, 32\]$",
    ):
        load_actor(wider, tmp_path / "actor.npz", make_env("lunar-lander"))
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match=r"junk.npz is not an actor file"):
        load_actor(config, tmp_path / "junk.npz", make_env("lunar-lander"))
