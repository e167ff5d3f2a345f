"""The method registry: the one list of method ids, and the configs each method refuses."""

from __future__ import annotations

from pathlib import Path

import pytest

from gc_lib.methods.registry import METHODS, check, configure, get_method
from schemas.presets import ConfigError


def test_every_method_is_registered_once_under_its_own_id() -> None:
    assert all(m.id == key for key, m in METHODS.items())
    assert list(METHODS)[:2] == ["gc", "base"]
    assert len(METHODS) == 13


def test_an_unknown_method_is_refused_naming_the_known_ones() -> None:
    with pytest.raises(ConfigError, match=r"^method: unknown method 'magic' \(known: gc, base,"):
        configure("lunar-lander", "smoke", method="magic")
    with pytest.raises(ConfigError, match=r"^method: unknown method 'magic'"):
        get_method("magic")


def test_benchmark_methods_are_refused_on_a_gymnasium_environment() -> None:
    with pytest.raises(
        ConfigError,
        match=r"^method: spdl needs a fixed-length scenario encoder, which Pendulum-v1 does "
        r"not have; use one of gc, base, gc-no-mutation, gc-no-crossover, random-failure, "
        r"single-run$",
    ):
        configure("Pendulum-v1", "smoke", method="spdl")
    assert configure("Pendulum-v1", "smoke", method="random-failure").method == "random-failure"


def test_an_sb3_only_method_gets_sb3_and_refuses_another_backend() -> None:
    assert configure("lunar-lander", "smoke", method="rararl").agent.backend == "sb3"
    assert configure("lunar-lander", "smoke", method="rarl").agent.backend == "sbx"
    with pytest.raises(ConfigError, match=r"^agent.backend: rararl needs risk-sensitive"):
        configure("lunar-lander", "smoke", method="rararl", overrides={"agent.backend": "sbx"})


def test_methods_with_several_agents_refuse_a_warm_start(tmp_path: Path) -> None:
    for method in ("rarl", "poet"):
        with pytest.raises(ConfigError, match=f"^init_from: {method} cannot start from a single"):
            configure(
                "lunar-lander", "smoke", method=method, overrides={"init_from": str(tmp_path)}
            )
    config = configure("lunar-lander", "smoke", method="gc")
    assert check(config) is METHODS["gc"]
