"""Random scenarios of a benchmark, drawn from exactly the stock distribution.

A random genome is the realised tape of the benchmark reset with an empty genome: every draw
falls back to the seed's stream and is recorded, giving one gene per scenario draw (17 for
LunarLander). The GA's initial population, its mutations, ``base`` training and the test set
are all made this way.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Literal

import numpy as np

from gc_lib.benchmarks import make_env
from gc_lib.genome.seeding import (
    TEST_SEED_BASE,
    VALIDATION_SEED_BASE,
    gate_seed,
    genome_seed,
    stream,
)
from schemas import Genome

HeldOutSplit = Literal["test", "validation"]
_SPLIT_BASE: dict[str, int] = {"test": TEST_SEED_BASE, "validation": VALIDATION_SEED_BASE}


class ScenarioSampler:
    """Draws random genomes of one benchmark (owns one environment to realise them).

    Args:
        benchmark: the benchmark (a built-in one or a gymnasium id), made with its default options.
    """

    def __init__(self, benchmark: str) -> None:
        self.benchmark = benchmark
        self._env = make_env(benchmark)

    def genome(self, seed: int) -> Genome:
        """The random scenario of ``seed``, with all its draws as genes.

        Args:
            seed: the genome's seed.
        """
        empty = Genome(benchmark=self.benchmark, seed=seed)  # type: ignore[arg-type]
        self._env.reset(options={"genome": empty})
        return self._env.recorded_genome()

    def random(self, rng: np.random.Generator) -> Genome:
        """A random scenario with a fresh seed from ``rng``.

        Args:
            rng: draws the seed (`gc_lib.genome.seeding.genome_seed`).
        """
        return self.genome(genome_seed(rng))

    def realise(self, genome: Genome) -> Genome:
        """The scenario ``genome`` draws at reset: one gene per draw (fallback draws included,
        unused genes dropped). Every benchmark here draws its whole scenario at reset.

        Args:
            genome: a genome of the sampler's benchmark.
        """
        self._env.reset(options={"genome": genome})
        return self._env.recorded_genome()

    def describe(self, genome: Genome) -> str:
        """What the scenario does, in words, from the benchmark's reset info: its actuator
        failure (``main_engine at 63 % from step 47``); empty if the benchmark says none.

        Args:
            genome: a genome of the sampler's benchmark.
        """
        _, info = self._env.reset(options={"genome": genome})
        return failure_text(info)

    @property
    def genes_used(self) -> int:
        """Genes of its own the last realised genome consumed (the rest came from its seed)."""
        return self._env.tape.genes_used

    def close(self) -> None:
        self._env.close()


def failure_text(info: dict[str, Any]) -> str:
    """An actuator failure of reset info (``failure_step``, ``failure_severity`` and the failed
    part's name under ``failure_<part>``) in words; empty without one.

    Args:
        info: a scenario environment's reset info.
    """
    parts = [k for k in info if k.startswith("failure_") and k not in _FAILURE_NUMBERS]
    if not parts or not info.keys() >= _FAILURE_NUMBERS:
        return ""
    severity, step = float(info["failure_severity"]), int(info["failure_step"])
    return f"{info[parts[0]]} at {100 * severity:.0f} % from step {step}"


_FAILURE_NUMBERS = {"failure_step", "failure_severity"}


def validation_scenarios(benchmark: str, run_seed: int, size: int) -> list[Genome]:
    """Random scenarios a method may select with (FPO's J, POET's best agent).

    Their seeds come from the run's own stream, below the test seeds: selecting on them never
    looks at the test set.

    Args:
        benchmark: the benchmark.
        run_seed: the run's seed (its ``evaluation`` stream draws the seeds).
        size: how many scenarios.
    """
    rng = stream(run_seed, "evaluation", 0)
    return [Genome(benchmark=benchmark, seed=genome_seed(rng)) for _ in range(size)]  # type: ignore[arg-type]


def held_out_scenarios(benchmark: str, size: int, split: HeldOutSplit = "test") -> list[Genome]:
    """A fixed held-out set of a benchmark: seeds ``TEST_SEED_BASE + i`` (``split="test"``) or
    ``VALIDATION_SEED_BASE + i`` (``"validation"``), i < size.

    The same for every method and run seed, so their failure rates are directly comparable; a
    larger test set extends a smaller one. The validation set (which selects a run's policy)
    shares no scenario with the test set (which scores it).

    Args:
        benchmark: the benchmark.
        size: how many scenarios.
        split: ``"test"`` or ``"validation"``.
    """
    sampler = ScenarioSampler(benchmark)
    try:
        return [sampler.genome(_SPLIT_BASE[split] + i) for i in range(size)]
    finally:
        sampler.close()


def gate_scenarios(benchmark: str, stream_index: int, size: int) -> list[Genome]:
    """The scenarios of promotion gate stream ``stream_index`` (`gc_lib.genome.seeding`): a
    fresh held-out set for every gate, shared with no training, test, validation or other
    gate's scenario.

    Args:
        benchmark: the benchmark.
        stream_index: the gate stream (`gc_lib.genome.seeding.gate_seed`).
        size: how many scenarios (at most ``GATE_STREAM``).
    """
    sampler = ScenarioSampler(benchmark)
    try:
        return [sampler.genome(gate_seed(stream_index, i)) for i in range(size)]
    finally:
        sampler.close()


def realise_all(benchmark: str, genomes: Sequence[Genome]) -> list[Genome]:
    """`ScenarioSampler.realise` of each genome, with one environment.

    Args:
        benchmark: the benchmark of the genomes.
        genomes: the genomes, realised in order.
    """
    sampler = ScenarioSampler(benchmark)
    try:
        return [sampler.realise(g) for g in genomes]
    finally:
        sampler.close()
