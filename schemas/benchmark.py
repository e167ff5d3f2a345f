"""Benchmarks: the paper's five, and any registered gymnasium environment by its id.

A *benchmark* names where scenarios come from: one of the five built-in benchmarks
(``lunar-lander``, ...), each a scenario environment of `gc_lib.benchmarks`, or a gymnasium id
(``Pendulum-v1``, ``my_package:MyEnv-v0``) whose scenario is whatever the environment draws from
its ``np_random`` (`gc_lib.benchmarks.gym_env`). Validation accepts either form; whether an
id is registered is checked when its environment is made.
"""

import re
from typing import Annotated, Literal, get_args

from pydantic import AfterValidator

BuiltinBenchmark = Literal[
    "lunar-lander", "bipedal-walker-hardcore", "bipedal-walker-system", "hopper", "walker"
]
"""CLI / config name of a built-in benchmark. Each maps to one registered gymnasium id."""

BENCHMARK_IDS: tuple[str, ...] = get_args(BuiltinBenchmark)

ENV_ID_PATTERN = re.compile(r"^(?:[A-Za-z_][\w.]*:)?(?:[\w.-]+/)?[A-Za-z][\w.-]*-v\d+$")
"""A gymnasium id: ``[module:][namespace/]Name-vN``."""


def is_builtin(benchmark: str) -> bool:
    return benchmark in BENCHMARK_IDS


def _check_benchmark(value: str) -> str:
    if is_builtin(value) or ENV_ID_PATTERN.match(value):
        return value
    raise ValueError(
        f"unknown benchmark {value!r} (known: {', '.join(BENCHMARK_IDS)}; or a gymnasium id "
        "such as Pendulum-v1)"
    )


BenchmarkId = Annotated[str, AfterValidator(_check_benchmark)]
"""A built-in benchmark or a gymnasium environment id."""


def slug(benchmark: str) -> str:
    """The benchmark in names (MLflow experiment and model, run directories): ``/`` and ``:``
    become ``-``."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", benchmark)


CONTROLLER_BENCHMARKS: tuple[str, ...] = ("lunar-lander",)
"""Benchmarks with a hand-written controller (LunarLander: gymnasium's heuristic lander) that
``agent.warmup_actions="heuristic"`` can take its warm-up actions from."""

EPISODE_BUDGETS: dict[str, int] = {
    "lunar-lander": 1000,
    "bipedal-walker-hardcore": 2000,
    "bipedal-walker-system": 2000,
    "hopper": 1000,
    "walker": 1000,
}
"""Each built-in benchmark's documented step budget per episode (the stock time limit: 2000
for the hardcore BipedalWalker, 1000 for the others). ``env.max_episode_steps`` defaults to it;
an episode that has not reached its goal within it is a failure. The environment classes use
the same numbers as their defaults (checked by the tests). A gymnasium environment keeps its
registered time limit unless ``env.max_episode_steps`` is set."""
