"""The training backends: either one's policy file names its backend and algorithm, loads
without being told, and a warm start refuses a policy of another backend."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv

from gc_lib.benchmarks import make_env
from gc_lib.rl.agents import load_policy_file, make_agent, save_checkpoint
from gc_lib.rl.backends import policy_file, zip_identity
from gc_lib.rl.training import warm_start_source
from schemas.presets import build_config
from tests.agent_state import BACKENDS, same_weights


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize(("benchmark", "algorithm"), [("lunar-lander", "sac"), ("hopper", "td3")])
def test_a_policy_file_says_what_wrote_it_and_loads(
    tmp_path: Path, backend: str, benchmark: str, algorithm: str
) -> None:
    config = build_config(benchmark, "smoke", overrides={"agent.backend": backend})
    assert config.agent.algorithm == algorithm
    model = make_agent(config.agent, DummyVecEnv([lambda: make_env(benchmark)]), seed=0)
    save_checkpoint(model, tmp_path, with_buffer=False)
    assert zip_identity(tmp_path / "policy.zip") == (backend, algorithm)
    loaded = load_policy_file(tmp_path / "policy.zip")
    assert same_weights(loaded, model)
    obs = np.zeros((3, *model.observation_space.shape), dtype=np.float32)
    assert np.array_equal(
        loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0]
    )


def test_a_file_that_is_no_policy_is_refused_in_one_line(tmp_path: Path) -> None:
    (tmp_path / "policy.zip").write_text("not a zip")
    with pytest.raises(ValueError, match=r"is not a policy file saved by SB3 or SBX"):
        zip_identity(tmp_path / "policy.zip")


def test_a_warm_start_from_another_backend_is_refused(tmp_path: Path) -> None:
    source = build_config("lunar-lander", "smoke", overrides={"agent.backend": "sb3"})
    model = make_agent(source.agent, DummyVecEnv([lambda: make_env("lunar-lander")]), seed=0)
    save_checkpoint(model, tmp_path, with_buffer=False)
    warm = build_config("lunar-lander", "smoke", overrides={"init_from": str(tmp_path)})
    assert warm.agent.backend == "sbx"
    with pytest.raises(
        ValueError,
        match=r"^init_from: .*policy.zip holds a sb3 sac policy; this run trains sbx sac",
    ):
        warm_start_source(warm, tmp_path)
    missing = warm.model_copy(update={"init_from": str(tmp_path / "nowhere")})
    with pytest.raises(ValueError, match=r"^init_from: no policy.zip in .*nowhere$"):
        warm_start_source(missing, tmp_path / "nowhere")


def test_a_warm_start_must_match_the_network_and_the_spaces(tmp_path: Path) -> None:
    """The policy file says its layer sizes and spaces; a config that would train another
    network, or on another benchmark, is refused naming both sides."""
    source = build_config("lunar-lander", "smoke")
    model = make_agent(source.agent, DummyVecEnv([lambda: make_env("lunar-lander")]), seed=0)
    save_checkpoint(model, tmp_path, with_buffer=False)
    info = policy_file(tmp_path / "policy.zip")
    assert (info.net_arch, info.observation_shape, info.action_shape) == ([16, 16], (8,), (2,))
    wider = build_config(
        "lunar-lander",
        "smoke",
        overrides={"init_from": str(tmp_path), "agent.net_arch": [32, 32]},
    )
    with pytest.raises(
        ValueError,
        match=r"^init_from: .*policy.zip holds \[16, 16\] networks; this run's agent.net_arch "
        r"is \[32, 32\] \(set agent.net_arch=\[16, 16\] to start from it\)$",
    ):
        warm_start_source(wider, tmp_path)
    walker = build_config("bipedal-walker-system", "smoke", overrides={"init_from": str(tmp_path)})
    with pytest.raises(
        ValueError,
        match=r"^init_from: .*policy.zip acts on observations of shape \(8,\) with actions of "
        r"shape \(2,\); bipedal-walker-system has \(24,\) and \(4,\)$",
    ):
        warm_start_source(walker, tmp_path)
    same = build_config("lunar-lander", "smoke", overrides={"init_from": str(tmp_path)})
    assert warm_start_source(same, tmp_path) == tmp_path


def test_sbx_exploration_is_seeded_and_keyed_by_the_policy() -> None:
    """Same seed, same stochastic actions; the policy's key moves on with every call."""
    config = build_config("lunar-lander", "smoke")
    model = make_agent(config.agent, DummyVecEnv([lambda: make_env("lunar-lander")]), seed=0)
    obs = np.zeros((4, 8), dtype=np.float32)
    model.set_random_seed(7)
    first = model.predict(obs, deterministic=False)[0]
    second = model.predict(obs, deterministic=False)[0]
    model.set_random_seed(7)
    assert np.array_equal(model.predict(obs, deterministic=False)[0], first)
    assert not np.array_equal(first, second)
    assert first.shape == (4, 2) and np.all(np.abs(first) <= 1)
    single = model.predict(obs[0], deterministic=False)[0]
    assert single.shape == (2,)


def test_a_policy_zip_with_garbled_fields_is_refused_in_one_line(tmp_path: Path) -> None:
    """A zip whose records SB3 cannot read (here: the spaces' serialized fields overwritten)
    is a ValueError naming the file, whatever SB3's loader raises deep inside."""
    import json
    import zipfile

    config = build_config("lunar-lander", "smoke", overrides={"agent.backend": "sb3"})
    model = make_agent(config.agent, DummyVecEnv([lambda: make_env("lunar-lander")]), seed=0)
    save_checkpoint(model, tmp_path, with_buffer=False)
    good, bad = tmp_path / "policy.zip", tmp_path / "garbled.zip"
    with zipfile.ZipFile(good) as source, zipfile.ZipFile(bad, "w") as target:
        for item in source.infolist():
            content = source.read(item)
            if item.filename == "data":
                data = json.loads(content)
                for key in ("observation_space", "action_space", "policy_kwargs"):
                    data[key][":serialized:"] = "bm90IGEgcGlja2xl"  # "not a pickle"
                content = json.dumps(data).encode()
            if item.filename == "policy.pth":
                content = b"\x00" * 64
            target.writestr(item, content)
    with pytest.raises(ValueError, match=r"garbled.zip is not a loadable sb3 sac policy: "):
        load_policy_file(bad)


@pytest.mark.parametrize("backend", BACKENDS)
def test_training_leaves_no_folders_in_the_temporary_directory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, backend: str
) -> None:
    """SB3's default logger made an ``SB3-<time>`` folder in the temporary directory at every
    ``learn`` (one per epoch of every run): a made agent and a loaded one learn without."""
    import tempfile

    from gc_lib.rl.agents import load_agent
    from gc_lib.rl.training import learn_steps

    temporary = tmp_path / "tmp"
    temporary.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(temporary))
    config = build_config("lunar-lander", "smoke", overrides={"agent.backend": backend})
    env = DummyVecEnv([lambda: make_env("lunar-lander")])
    model = make_agent(config.agent, env, seed=0)
    learn_steps(model, 20, seed=0, progress=None)
    save_checkpoint(model, tmp_path / "checkpoint", with_buffer=False)
    loaded = load_agent(config.agent, tmp_path / "checkpoint", env)
    learn_steps(loaded, 20, seed=1, progress=None)
    assert loaded.num_timesteps == 40
    assert not list(temporary.glob("SB3-*"))  # (torch may keep a cache folder there)
