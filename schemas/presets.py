"""Presets: hyper-parameters as data, keyed by benchmark then preset name.

- ``paper``: the paper's settings (section "Experiments": SAC gamma 0.99, lr 1e-4, batch 100,
  buffer 1e6 for the BipedalWalkers and LunarLander; TD3 gamma 0.98, lr 3e-4, batch 100, buffer
  2e5 for Hopper and Walker; [400, 300] ReLU nets with Adam; Table "Training Duration and
  Testing Resolution"; GA M_pop 100, curriculum 300 (BipedalWalkers) or 100, p_mu 0.1).
- ``demo``: sized for 2 CPU cores (LunarLander: rl-zoo3's LunarLanderContinuous SAC
  hyper-parameters on [64, 64] nets, ~13 minutes: 100k training steps, where the first
  landings appear). See docs/results.md for what each reaches.
- ``smoke``: tiny nets and budgets, finishes in well under 2 minutes; used by the tests.

`build_config` merges a preset with dotted ``--set`` overrides and validates the result.
"""

from __future__ import annotations

import copy
import re
from typing import Any

from pydantic import ValidationError

from schemas.benchmark import ENV_ID_PATTERN
from schemas.config import RunConfig

PresetName = str
PRESET_NAMES: tuple[str, ...] = ("smoke", "demo", "paper")

_SAC_PAPER: dict[str, Any] = {
    "algorithm": "sac",
    "backend": "sbx",
    "net_arch": [400, 300],
    "learning_rate": 1e-4,
    "gamma": 0.99,
    "batch_size": 100,
    "buffer_size": 1_000_000,
}
_TD3_PAPER: dict[str, Any] = {
    "algorithm": "td3",
    "backend": "sbx",
    "net_arch": [400, 300],
    "learning_rate": 3e-4,
    "gamma": 0.98,
    "batch_size": 100,
    "buffer_size": 200_000,
}
_SAC_DEMO: dict[str, Any] = {  # rl-zoo3's LunarLanderContinuous SAC, on [64, 64] nets
    "algorithm": "sac",
    "backend": "sbx",
    "net_arch": [64, 64],
    "learning_rate": 7.3e-4,
    "gamma": 0.99,
    "batch_size": 256,
    "buffer_size": 1_000_000,
    "tau": 0.01,
    "learning_starts": 5_000,
    "train_freq": 8,  # 8 updates fused every 8 steps: one update per step, as rl-zoo3's
    "gradient_steps": 8,
}
# LunarLander's demo: the first 5000 steps are gymnasium's hand-written lander's actions (the
# replay buffer starts with landings) and SB3's default learning rate; with rl-zoo3's 7.3e-4
# and random warm-up actions, 3 of 5 seeds hovered to the time limit (docs/results.md, "The
# demo's learner").
_SAC_LUNAR_DEMO: dict[str, Any] = {
    **_SAC_DEMO,
    "learning_rate": 3e-4,
    "warmup_actions": "heuristic",
}
_TD3_DEMO: dict[str, Any] = {**_TD3_PAPER, "net_arch": [64, 64], "learning_starts": 2_000}


def _smoke_agent(algorithm: str) -> dict[str, Any]:
    return {
        "algorithm": algorithm,
        "backend": "sbx",
        "net_arch": [16, 16],
        "learning_rate": 1e-3,
        "gamma": 0.99,
        "batch_size": 32,
        "buffer_size": 5_000,
        "learning_starts": 100,
    }


def _ga(*, population: int, curriculum: int, max_iterations: int = 20) -> dict[str, Any]:
    return {
        "population_size": population,
        "curriculum_size": curriculum,
        "mutation_prob": 0.1,
        "max_iterations": max_iterations,
    }


def _smoke(*, algorithm: str, max_episode_steps: int) -> dict[str, Any]:
    return {
        "epochs": 2,
        "steps_per_epoch": 300,
        "test_set_size": 8,
        "validation_set_size": 4,
        "final_test_set_size": 8,
        "rollout_envs": 8,
        "render_failures": 1,
        "env": {"max_episode_steps": max_episode_steps},
        "agent": _smoke_agent(algorithm),
        "ga": _ga(population=8, curriculum=8, max_iterations=3),
    }


def _paper(
    *, epochs: int, steps: int, test: int, agent: dict[str, Any], curriculum: int
) -> dict[str, Any]:
    """Paper Table "Training Duration and Testing Resolution" + section "Evaluation"."""
    return {
        "epochs": epochs,
        "steps_per_epoch": steps,
        "test_set_size": test,
        "validation_set_size": min(test, 1000),
        "final_test_set_size": test,
        "agent": agent,
        "ga": _ga(population=100, curriculum=curriculum),
        "render_every": 10,
    }


def _demo(
    *, agent: dict[str, Any], test: int, population: int, rollout_envs: int = 100
) -> dict[str, Any]:
    """A CPU-sized run of 4 epochs × 5 000 steps (the pipeline at work, not a trained agent)."""
    return {
        "epochs": 4,
        "steps_per_epoch": 5_000,
        "test_set_size": test,
        "validation_set_size": test,
        "rollout_envs": rollout_envs,
        "agent": agent,
        "ga": _ga(population=population, curriculum=population, max_iterations=3),
    }


_SAC_WALKER_DEMO = {**_SAC_DEMO, "learning_starts": 2_000}


def _demo_100k(*, agent: dict[str, Any]) -> dict[str, Any]:
    """10 epochs × 10 000 steps with validation and a 1000-scenario final test: where a
    LunarLander-sized task starts to be solved on 2 CPU cores."""
    return {
        "epochs": 10,
        "steps_per_epoch": 10_000,
        "test_set_size": 200,
        "validation_set_size": 200,
        "final_test_set_size": 1000,
        "agent": agent,
        "ga": _ga(population=100, curriculum=100, max_iterations=5),
    }


PRESETS: dict[str, dict[str, dict[str, Any]]] = {
    "lunar-lander": {
        "paper": _paper(epochs=80, steps=10_000, test=2500, agent=_SAC_PAPER, curriculum=100),
        "demo": _demo_100k(agent=_SAC_LUNAR_DEMO),
        "smoke": _smoke(algorithm="sac", max_episode_steps=120),
    },
    "bipedal-walker-hardcore": {
        "paper": _paper(epochs=350, steps=100_000, test=1000, agent=_SAC_PAPER, curriculum=300),
        "demo": _demo(agent=_SAC_WALKER_DEMO, test=50, population=50, rollout_envs=50),
        "smoke": _smoke(algorithm="sac", max_episode_steps=60),
    },
    "bipedal-walker-system": {
        "paper": _paper(epochs=30, steps=100_000, test=2500, agent=_SAC_PAPER, curriculum=300),
        "demo": _demo(agent=_SAC_WALKER_DEMO, test=50, population=50, rollout_envs=50),
        "smoke": _smoke(algorithm="sac", max_episode_steps=60),
    },
    "hopper": {
        "paper": _paper(epochs=40, steps=50_000, test=2500, agent=_TD3_PAPER, curriculum=100),
        "demo": _demo(agent=_TD3_DEMO, test=100, population=100),
        "smoke": _smoke(algorithm="td3", max_episode_steps=400),
    },
    "walker": {
        "paper": _paper(epochs=60, steps=50_000, test=2500, agent=_TD3_PAPER, curriculum=100),
        "demo": _demo(agent=_TD3_DEMO, test=100, population=100),
        "smoke": _smoke(algorithm="td3", max_episode_steps=400),
    },
}


COMMAND_LINE_FIELDS = frozenset({"benchmark", "method", "preset", "seed"})
"""Fields the command line (and a comparison row) sets: an override may not replace them."""


_SAC_GENERIC: dict[str, Any] = {  # SB3's SAC defaults, on [64, 64] nets
    "algorithm": "sac",
    "backend": "sbx",
    "net_arch": [64, 64],
    "learning_rate": 3e-4,
    "gamma": 0.99,
    "batch_size": 256,
    "buffer_size": 1_000_000,
    "learning_starts": 1_000,
}

GENERIC_PRESETS: dict[str, dict[str, Any]] = {
    "demo": _demo_100k(agent=_SAC_GENERIC),
    "smoke": {**_smoke(algorithm="sac", max_episode_steps=100)},
}
"""Presets of a gymnasium environment (any ``--env-id``): SAC with SB3's defaults. ``paper``
is the paper's setting of its own benchmarks only."""


class ConfigError(ValueError):
    """A preset, override or config value is invalid; the message names the field."""


def _set_dotted(tree: dict[str, Any], dotted: str, value: Any) -> None:
    keys = dotted.split(".")
    node = tree
    for key in keys[:-1]:
        child = node.get(key)
        if child is None:
            child = node[key] = {}
        elif not isinstance(child, dict):
            raise ConfigError(f"{dotted}: {key!r} is not a section")
        node = child
    node[keys[-1]] = value


def format_validation_error(error: ValidationError) -> str:
    """One line naming the first bad field, the rule and the value given, e.g.
    ``ga.mutation_prob: Input should be less than or equal to 1 (got 2)``."""
    first = error.errors()[0]
    if first["type"] == "json_invalid":  # a truncated or hand-broken file
        return f"not valid JSON ({first['msg'].removeprefix('Invalid JSON: ')})"
    more = len(error.errors()) - 1
    suffix = f" (and {more} more error{'s' if more > 1 else ''})" if more else ""
    message = first["msg"].removeprefix("Value error, ")  # a validator's own words
    if first["type"] != "value_error" and _shown(first.get("input")):
        message += f" (got {first['input']!r})"  # a validator's words name the value already
    loc = ".".join(str(part) for part in first["loc"] if not _union_branch(part))
    if not loc:  # a model-level check: its message names the field itself
        return f"{message}{suffix}"
    if first["type"] == "value_error" and _FIELD_FIRST.match(message):
        return f"{loc}.{message}{suffix}"  # a section's check naming its own field
    return f"{loc}: {message}{suffix}"


_FIELD_FIRST = re.compile(r"^\w+: ")


_TYPE_TAGS = frozenset({"int", "float", "str", "bool", "list", "dict", "tuple", "none"})


def _union_branch(part: object) -> bool:
    """A ``loc`` part naming which member of a union pydantic tried (``int``,
    ``function-after[...]``), not a field: left out of the field's dotted name."""
    if isinstance(part, int):
        return False
    text = str(part)
    return text in _TYPE_TAGS or not re.fullmatch(r"\w+", text)


def _shown(value: Any) -> bool:
    """Whether a value given is short enough to quote in a one-line message."""
    if isinstance(value, dict):
        return False
    return len(repr(value)) <= 80


def build_config(
    benchmark: str,
    preset: str,
    *,
    method: str = "gc",
    seed: int = 0,
    overrides: dict[str, Any] | None = None,
) -> RunConfig:
    """Preset + overrides -> validated `RunConfig`; `ConfigError` (one line) when invalid."""
    if benchmark in PRESETS:
        presets = PRESETS[benchmark]
    elif ENV_ID_PATTERN.match(benchmark):
        presets = GENERIC_PRESETS
    else:
        known = ", ".join(sorted(PRESETS))
        raise ConfigError(
            f"benchmark: unknown benchmark {benchmark!r} (known: {known}; or a gymnasium id "
            "such as Pendulum-v1)"
        )
    if preset not in presets:
        known = ", ".join(p for p in PRESET_NAMES if p in presets)
        raise ConfigError(f"preset: unknown preset {preset!r} for {benchmark} (known: {known})")
    tree = copy.deepcopy(presets[preset])
    tree.update({"benchmark": benchmark, "method": method, "seed": seed, "preset": preset})
    for dotted, value in (overrides or {}).items():
        if dotted in COMMAND_LINE_FIELDS:
            raise ConfigError(f"{dotted}: set by its own option (--{dotted}), not by an override")
        _set_dotted(tree, dotted, value)
    try:
        return RunConfig.model_validate(tree)
    except ValidationError as error:
        raise ConfigError(format_validation_error(error)) from None
