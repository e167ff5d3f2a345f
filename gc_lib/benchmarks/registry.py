"""Benchmark registry: CLI name -> gymnasium id, environment class and default base algorithm."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from gc_lib.benchmarks.gym_env import GymScenarioEnv
from gc_lib.benchmarks.lunar_lander import heuristic_actions
from gc_lib.benchmarks.scenario_env import ScenarioMixin
from schemas import BENCHMARK_IDS
from schemas.benchmark import BuiltinBenchmark, is_builtin

ScenarioEnv = ScenarioMixin | GymScenarioEnv
"""What `make_env` gives: reset with ``options={"genome": ...}``, ``tape``, ``genome``,
``recorded_genome()``, and ``failure`` / ``outcome`` in the last step's info."""


@dataclass(frozen=True)
class BenchmarkSpec:
    """Static facts about one benchmark."""

    id: BuiltinBenchmark
    gym_id: str
    entry_point: str
    """``module:Class`` of its environment, imported on first use (`env_class`): a run of one
    benchmark does not import the others' simulators (MuJoCo's 0.3 s for a LunarLander run)."""
    algorithm: str
    """Base RL algorithm the paper pairs with it (``sac`` or ``td3``)."""
    failure_definition: str

    @property
    def env_class(self) -> type[gym.Env]:
        """Its environment class."""
        module, name = self.entry_point.split(":")
        return getattr(importlib.import_module(module), name)

    def make(self, render_mode: str | None = None, **kwargs: Any) -> ScenarioMixin:
        """A bare environment instance (no gymnasium wrappers), for rollouts and training.

        Args:
            render_mode: gymnasium's render mode (None: no rendering).
            **kwargs: the environment class's other keyword arguments (``max_episode_steps``).
        """
        return self.env_class(render_mode=render_mode, **kwargs)  # type: ignore[return-value]


BENCHMARKS: dict[str, BenchmarkSpec] = {
    "lunar-lander": BenchmarkSpec(
        id="lunar-lander",
        gym_id="gc/LunarLanderFailure-v0",
        entry_point="gc_lib.benchmarks.lunar_lander:LunarLanderFailure",
        algorithm="sac",
        failure_definition=(
            "the body touches the ground (crash), the lander leaves the screen sideways, or it "
            "has not come to rest when the step budget (1000 steps) runs out"
        ),
    ),
    "bipedal-walker-hardcore": BenchmarkSpec(
        id="bipedal-walker-hardcore",
        gym_id="gc/BipedalWalkerHardcoreScenario-v0",
        entry_point="gc_lib.benchmarks.bipedal_walker:BipedalWalkerHardcoreScenario",
        algorithm="sac",
        failure_definition=(
            "the hull touches the ground, the walker leaves the start backwards, or it has not "
            "reached the end of the course when the step budget (2000 steps) runs out"
        ),
    ),
    "bipedal-walker-system": BenchmarkSpec(
        id="bipedal-walker-system",
        gym_id="gc/BipedalWalkerSystemFailure-v0",
        entry_point="gc_lib.benchmarks.bipedal_walker:BipedalWalkerSystemFailure",
        algorithm="sac",
        failure_definition="as bipedal-walker-hardcore, on the fixed course",
    ),
    "hopper": BenchmarkSpec(
        id="hopper",
        gym_id="gc/HopperPayload-v0",
        entry_point="gc_lib.benchmarks.mujoco_payload:HopperPayload",
        algorithm="td3",
        failure_definition="the payload touches the ground within the step budget (1000 steps)",
    ),
    "walker": BenchmarkSpec(
        id="walker",
        gym_id="gc/WalkerPayload-v0",
        entry_point="gc_lib.benchmarks.mujoco_payload:WalkerPayload",
        algorithm="td3",
        failure_definition="the payload touches the ground within the step budget (1000 steps)",
    ),
}
assert set(BENCHMARKS) == set(BENCHMARK_IDS), "schemas.BenchmarkId and the registry disagree"

for _spec in BENCHMARKS.values():
    if _spec.gym_id not in gym.registry:
        gym.register(id=_spec.gym_id, entry_point=_spec.entry_point)


def get_benchmark(benchmark: str) -> BenchmarkSpec:
    """The spec of ``benchmark``; a `KeyError` naming the known ones otherwise.

    Args:
        benchmark: a built-in benchmark's name.
    """
    try:
        return BENCHMARKS[benchmark]
    except KeyError:
        known = ", ".join(sorted(BENCHMARKS))
        raise KeyError(f"unknown benchmark {benchmark!r} (known: {known})") from None


def controller(benchmark: str) -> Callable[[np.ndarray], np.ndarray]:
    """The benchmark's hand-written controller, a batch policy (``agent.warmup_actions``).

    Args:
        benchmark: a benchmark's name (ValueError for one without a controller: all but
            ``lunar-lander``).
    """
    if benchmark == "lunar-lander":
        return heuristic_actions
    raise ValueError(f"{benchmark} has no hand-written controller")


def episode_budget(benchmark: str, **kwargs: Any) -> int | None:
    """The step budget an environment made with ``kwargs`` plays episodes to.

    Args:
        benchmark: a built-in benchmark's name or a gymnasium id.
        **kwargs: the environment's keyword arguments (`gc_lib.benchmarks.options.env_kwargs`).
    """
    env = make_env(benchmark, **kwargs)
    budget = env.max_episode_steps
    env.close()
    return budget


def make_env(benchmark: str, render_mode: str | None = None, **kwargs: Any) -> ScenarioEnv:
    """A bare environment of a built-in benchmark, or a `GymScenarioEnv` of a gymnasium id
    (``failure`` and ``scenario_steps`` apply to those only: a built-in benchmark given them
    is refused, ValueError, rather than silently built without them).

    Args:
        benchmark: a built-in benchmark's name or a gymnasium id.
        render_mode: gymnasium's render mode (None: no rendering).
        **kwargs: the environment's keyword arguments (`gc_lib.benchmarks.options.env_kwargs`).
    """
    if is_builtin(benchmark):
        given = sorted({"failure", "scenario_steps"} & kwargs.keys())
        if given:
            raise ValueError(
                f"{benchmark} defines its own failure and scenario; {' and '.join(given)} "
                "are for gymnasium environments"
            )
        return get_benchmark(benchmark).make(render_mode=render_mode, **kwargs)
    return GymScenarioEnv(benchmark, render_mode=render_mode, **kwargs)


def made_in_any_process(benchmark: str) -> bool:
    """Whether a fresh Python process can make ``benchmark`` from its name alone (a worker
    process of the run can): a built-in benchmark, a gymnasium id naming the module that
    registers it (``my_package.envs:MyEnv-v0``), or one gymnasium registers itself. An id
    registered only by code this process ran (a script's ``gym.register``) is not.

    Args:
        benchmark: a built-in benchmark's name or a gymnasium id.
    """
    if is_builtin(benchmark) or ":" in benchmark:
        return True
    spec = gym.envs.registration.registry.get(benchmark)
    entry = getattr(spec, "entry_point", None)
    return isinstance(entry, str) and entry.startswith(("gymnasium.", "gymnasium_robotics."))
