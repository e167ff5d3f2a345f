"""Every training method, registered once: the one list of method ids.

Everything that names methods derives from `METHODS`: the CLI's ``--method`` help and
``gcurriculum methods``, config checks (`check`), the comparisons, the dispatch of every
epoch. Adding a method is a new file with a `gc_lib.methods.method.Method` subclass (or an
instance of an existing one) and one line below; docs/methods.md walks through it.
"""

from __future__ import annotations

from typing import Any

from gc_lib.baselines.adversary_spec import AdversarySpec
from gc_lib.methods.adversarial import Adversarial
from gc_lib.methods.base_rl import BaseRL
from gc_lib.methods.environment_search import FPO, SPDL
from gc_lib.methods.genetic import GeneticCurriculum
from gc_lib.methods.method import Method
from gc_lib.methods.poet import POET
from schemas.benchmark import is_builtin
from schemas.config import RunConfig
from schemas.presets import ConfigError, build_config

METHODS: dict[str, Method] = {
    m.id: m
    for m in (
        GeneticCurriculum("gc", "Genetic Curriculum"),
        BaseRL("base", "base RL on random scenarios"),
        GeneticCurriculum("gc-no-mutation", "GC without mutation", use_mutation=False),
        GeneticCurriculum("gc-no-crossover", "GC without crossover", use_crossover=False),
        GeneticCurriculum("random-failure", "random failing scenarios", breed=False),
        GeneticCurriculum("single-run", "one failure scenario", single_scenario=True),
        Adversarial("rarl", "RARL: adversarial forces", AdversarySpec("force", 0.1)),
        Adversarial(
            "rararl",
            "RARARL: risk-averse vs risk-seeking, taking turns",
            AdversarySpec("turns", 0.0, risk=True),
        ),
        Adversarial(
            "pr-mdp", "PR-MDP: the adversary takes over", AdversarySpec("probabilistic", 0.1)
        ),
        Adversarial("nr-mdp", "NR-MDP: the adversary mixes in", AdversarySpec("noisy", 0.05)),
        SPDL("spdl", "SPDL: self-paced context distribution"),
        FPO("fpo", "FPO: Bayesian optimisation of the training setup"),
        POET("poet", "POET: evolving (env, agent) pairs"),
    )
}
"""The methods in table order (the paper's, then the baselines)."""


def method_ids() -> list[str]:
    return list(METHODS)


def get_method(method_id: str) -> Method:
    """The method called ``method_id``; `ConfigError` naming the known ones.

    Args:
        method_id: a method's id.
    """
    try:
        return METHODS[method_id]
    except KeyError:
        raise ConfigError(
            f"method: unknown method {method_id!r} (known: {', '.join(METHODS)})"
        ) from None


def check(config: RunConfig) -> Method:
    """The config's method, if it can run this config: `ConfigError` (one line) naming the
    field, if the method is unknown, needs what the benchmark lacks, cannot run on the
    backend, or cannot warm-start from ``init_from``.

    Args:
        config: the run's configuration.
    """
    method = get_method(config.method)
    if method.needs is not None and not is_builtin(config.benchmark):
        anywhere = ", ".join(m.id for m in METHODS.values() if m.needs is None)
        raise ConfigError(
            f"method: {method.id} needs {method.needs}, which {config.benchmark} does not "
            f"have; use one of {anywhere}"
        )
    if method.sb3_only is not None and config.agent.backend != "sb3":
        raise ConfigError(
            f"agent.backend: {method.id} needs {method.sb3_only}; use agent.backend=sb3"
        )
    if config.init_from is not None and not method.warm_start:
        raise ConfigError(f"init_from: {method.id} cannot start from a single policy")
    return method


def configure(
    benchmark: str,
    preset: str,
    *,
    method: str = "gc",
    seed: int = 0,
    overrides: dict[str, Any] | None = None,
) -> RunConfig:
    """`schemas.presets.build_config` for a method, checked (`check`): a method that runs on
    SB3 only gets ``agent.backend=sb3`` unless an override names a backend. `ConfigError`
    (one line, naming the field) for a config the method cannot run.

    Args:
        benchmark: the benchmark (a built-in one or a gymnasium id).
        preset: the preset's name.
        method: the method's id.
        seed: the run's seed.
        overrides: dotted field names and their values (None: none).
    """
    method_obj = get_method(method)
    overrides = dict(overrides or {})
    if method_obj.sb3_only is not None:
        overrides.setdefault("agent.backend", "sb3")
    config = build_config(benchmark, preset, method=method, seed=seed, overrides=overrides)
    check(config)
    return config
