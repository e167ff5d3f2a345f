"""The benchmark identifiers the pipeline knows, as one closed set validated everywhere."""

from typing import Literal, get_args

BenchmarkId = Literal[
    "lunar-lander", "bipedal-walker-hardcore", "bipedal-walker-system", "hopper", "walker"
]
"""CLI / config name of a benchmark. Each maps to one registered gymnasium id in `gc_lib`."""

BENCHMARK_IDS: tuple[str, ...] = get_args(BenchmarkId)

EPISODE_BUDGETS: dict[str, int] = {
    "lunar-lander": 1000,
    "bipedal-walker-hardcore": 2000,
    "bipedal-walker-system": 2000,
    "hopper": 1000,
    "walker": 1000,
}
"""Each benchmark's documented step budget per episode (the stock time limit: 2000 for the
hardcore BipedalWalker, 1000 for the others). ``env.max_episode_steps`` defaults to it; an
episode that has not reached its goal within it is a failure. The environment classes use the
same numbers as their defaults (checked by the tests)."""
