"""Presets validate; overrides with bad values fail naming the dotted field."""

from __future__ import annotations

import inspect

import pytest
from pydantic import ValidationError

from experiments.design import run_configs
from schemas.benchmark import EPISODE_BUDGETS
from schemas.config import CompareConfig, RunConfig, Variant
from schemas.presets import PRESET_NAMES, PRESETS, ConfigError, build_config


@pytest.mark.parametrize("benchmark", sorted(PRESETS))
@pytest.mark.parametrize("preset", PRESET_NAMES)
def test_every_preset_builds(benchmark: str, preset: str) -> None:
    config = build_config(benchmark, preset, method="gc", seed=3)
    assert config.benchmark == benchmark and config.preset == preset and config.seed == 3


def test_paper_preset_matches_the_paper() -> None:
    config = build_config("lunar-lander", "paper")
    assert (config.epochs, config.steps_per_epoch, config.test_set_size) == (80, 10_000, 2500)
    agent = config.agent
    assert (agent.algorithm, agent.gamma, agent.learning_rate) == ("sac", 0.99, 1e-4)
    assert (agent.batch_size, agent.buffer_size, agent.net_arch) == (100, 1_000_000, [400, 300])
    ga = config.ga
    assert (ga.population_size, ga.curriculum_size, ga.mutation_prob) == (100, 100, 0.1)
    assert ga.parent_selection == "shorter"


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"ga.mutation_prob": 1.5}, "ga.mutation_prob: Input should be less than or equal to 1"),
        ({"ga.population_size": 0}, "ga.population_size: Input should be greater than or equal"),
        ({"agent.net_arch": [64, 0]}, "agent.net_arch.1: Input should be greater than or equal"),
        ({"agent.ent_coef": -2}, "agent.ent_coef: must be 'auto' or a number > 0"),
        ({"ga.parent_selection": "longest"}, "ga.parent_selection: Input should be 'shorter'"),
        ({"ga.crossover_rate": 0.5}, "ga.crossover_rate: unknown field (known: population_size, "),
        ({"epochs": "many"}, "epochs: expected a number, got the text 'many'"),
        ({"epochs": True}, "epochs: expected a number, got the boolean true"),
        ({"agent.batch_size": "64"}, "agent.batch_size: expected a number, got the text '64'"),
        (
            {"ga.mutation_prob": 2},
            "ga.mutation_prob: Input should be less than or equal to 1 (got 2)",
        ),
        (
            {"ga.min_iterations": 50, "ga.max_iterations": 3},
            "ga.min_iterations: 50 is more than max_iterations (3)",
        ),
        (
            {"baselines.poet_reward_range": [300, 100]},
            "baselines.poet_reward_range: the lower bound 300 must be below the upper 100",
        ),
        ({"ga.population_size.x": 1}, "ga.population_size.x: 'population_size' is not a section"),
        ({"ga.random_share": 1.0}, "ga.random_share: Input should be less than 1"),
        ({"ga.consumption": "all"}, "ga.consumption: Input should be 'generation', 'shuffled'"),
        (
            {"adversary.steps_ratio": float("inf")},
            "adversary.steps_ratio: Input should be a finite",
        ),
        ({"agent.learning_rate": float("nan")}, "agent.learning_rate: Input should be a finite"),
        ({"baselines.spdl_kl_bound": float("-inf")}, "baselines.spdl_kl_bound: Input should be"),
        ({"label": "GC Sized"}, "label: String should match pattern"),
        ({"benchmark": "walker"}, "benchmark: set by its own option (--benchmark), not by an"),
        ({"method": "base"}, "method: set by its own option (--method)"),
        ({"seed": 4}, "seed: set by its own option (--seed)"),
    ],
)
def test_bad_override_names_the_field(overrides: dict, message: str) -> None:
    with pytest.raises(ConfigError) as info:
        build_config("lunar-lander", "smoke", overrides=overrides)
    assert str(info.value).startswith(message)
    assert "\n" not in str(info.value)


def test_unknown_benchmark_preset_and_method() -> None:
    with pytest.raises(ConfigError, match=r"^benchmark: unknown benchmark 'pong'"):
        build_config("pong", "smoke")
    with pytest.raises(ConfigError, match=r"^preset: unknown preset 'huge'"):
        build_config("lunar-lander", "huge")
    with pytest.raises(ConfigError, match=r"^method: String should match pattern"):
        build_config("lunar-lander", "smoke", method="Magic!")  # which ids exist: gc_lib


def test_overrides_apply_and_flatten_to_params() -> None:
    config = build_config(
        "lunar-lander", "smoke", overrides={"ga.mutation_prob": 0.25, "agent.net_arch": [8]}
    )
    params = config.flat_params()
    assert params["ga.mutation_prob"] == "0.25"
    assert params["agent.net_arch"] == "[8]"
    assert params["env.max_episode_steps"] == "120"
    assert RunConfig.model_validate_json(config.model_dump_json()) == config


@pytest.mark.parametrize("benchmark", sorted(PRESETS))
def test_demo_and_paper_presets_use_the_documented_episode_budget(benchmark: str) -> None:
    """2000 steps for the hardcore BipedalWalkers (the stock time limit), 1000 for the others:
    the same number in the schema, the environment class's default and the failure text."""
    from gc_lib.benchmarks import get_benchmark

    budget = EPISODE_BUDGETS[benchmark]
    assert budget == (2000 if benchmark.startswith("bipedal-walker") else 1000)
    spec = get_benchmark(benchmark)
    assert inspect.signature(spec.env_class).parameters["max_episode_steps"].default == budget
    assert spec.make().max_episode_steps == budget
    if benchmark != "bipedal-walker-system":  # its text says "as bipedal-walker-hardcore"
        assert f"({budget} steps)" in spec.failure_definition
    for preset in ("demo", "paper"):
        assert build_config(benchmark, preset).env.max_episode_steps == budget
    assert build_config(benchmark, "smoke").env.max_episode_steps < budget  # tests: shorter
    explicit = build_config(benchmark, "demo", overrides={"env.max_episode_steps": 50})
    assert explicit.env.max_episode_steps == 50


def test_comparison_rows_from_methods_and_variants() -> None:
    spec = CompareConfig(
        benchmark="lunar-lander",
        methods=["base"],
        seeds=2,
        variants=[
            Variant(
                label="gc-shuffled",
                method="gc",
                seeds=3,
                overrides={"ga.consumption": "shuffled"},
            )
        ],
        preset="smoke",
        overrides={"epochs": 1},
    )
    configs = run_configs(spec)
    assert [(c.name, c.seed) for c in configs] == [
        ("base", 0),
        ("gc-shuffled", 0),
        ("base", 1),
        ("gc-shuffled", 1),
        ("gc-shuffled", 2),
    ]
    assert configs[1].label == "gc-shuffled" and configs[0].label is None
    assert configs[1].ga.consumption == "shuffled" and configs[0].ga.consumption == "generation"
    assert all(c.epochs == 1 for c in configs)
    with pytest.raises(ValidationError, match="row labels must be distinct"):
        CompareConfig(
            benchmark="lunar-lander", methods=["gc"], variants=[Variant(label="gc", method="base")]
        )
    with pytest.raises(ValidationError, match="at least one method or variant"):
        CompareConfig(benchmark="lunar-lander")
    bad = spec.model_copy(
        update={"variants": [Variant(label="x", method="gc", overrides={"ga.mutation_prob": 2})]}
    )
    with pytest.raises(ConfigError, match=r"^x: ga.mutation_prob: Input should be less than"):
        run_configs(bad)


def test_a_row_listing_its_seeds_continues_only_those_starts() -> None:
    spec = CompareConfig(
        benchmark="lunar-lander",
        methods=["base"],
        variants=[Variant(label="gc-x", method="gc", seeds=[3, 1])],
        seeds=2,
        preset="smoke",
        starts=["runs/a", "runs/b", "runs/c", "runs/d"],
    )
    assert spec.variants[0].seeds == [1, 3]  # kept ascending
    assert spec.grid_seeds() == [0, 1, 3]
    runs = [(c.name, c.seed, c.init_from) for c in run_configs(spec)]
    assert runs == [
        ("base", 0, "runs/a"),
        ("base", 1, "runs/b"),
        ("gc-x", 1, "runs/b"),
        ("gc-x", 3, "runs/d"),
    ]
    assert [(c.name, c.seed) for c in run_configs(spec, {3})] == [("gc-x", 3)]
    with pytest.raises(
        ConfigError, match=r"seed 2 is not in the comparison \(its seeds are 0, 1, 3\)"
    ):
        run_configs(spec, {2})
    beyond = spec.model_dump()
    beyond["variants"][0]["seeds"] = [1, 4]
    with pytest.raises(
        ValidationError, match=r"starts: 4 start policies \(0..3\), but gc-x lists seed 4"
    ):
        CompareConfig.model_validate(beyond)
    for seeds, message in (
        ([], "an empty list"),
        ([2, 0, 2], "seed 2 listed twice"),
        ([-1], "greater than or equal to 0"),
    ):
        with pytest.raises(ValidationError, match=message):
            Variant(label="gc-x", method="gc", seeds=seeds)
