"""The figures of a search and its curriculum (`schemas.results.SearchStats`): lengths,
fallback draws, genetic distance, lineages, the bred share. Every method builds its stats here."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from gc_lib.genome.distance import mean_consecutive_distance
from gc_lib.rl.interface import CurriculumResult
from gc_lib.rl.rollout import EpisodeResult
from gc_lib.rl.scenarios import ScenarioSampler
from schemas import Genome
from schemas.results import SearchStats


def lineage_count(genomes: Sequence[Genome]) -> int:
    """How many lineages ``genomes`` come from: their distinct seeds (a bred scenario keeps a
    failing parent's seed, so each lineage is one founding failure's descendants).

    Args:
        genomes: the genomes (as bred, not realised).
    """
    return len({g.seed for g in genomes})


def curriculum_stats(
    genomes: Sequence[Genome], realised: Sequence[Genome], genes_used: Sequence[int] | None = None
) -> dict[str, float]:
    """Length, fallback and distance figures of a curriculum (for `SearchStats`).

    ``genes_used`` (per scenario, how many of its own genes it consumed) gives the fallback
    figures; without it they are computed as if every draw came from the genes.

    Args:
        genomes: the curriculum's genomes.
        realised: their realised scenarios, in the same order.
        genes_used: per scenario, how many of its own genes it consumed (None: all its draws).
    """
    if not genomes:
        return {}
    used = list(genes_used) if genes_used is not None else [len(r) for r in realised]
    fallback = [len(r) - u for r, u in zip(realised, used, strict=True)]
    return {
        "mean_genome_length": float(np.mean([len(g) for g in genomes])),
        "mean_realised_length": float(np.mean([len(r) for r in realised])),
        "fallback_share": float(np.mean([f > 0 for f in fallback])),
        "mean_fallback_draws": float(np.mean(fallback)),
        "curriculum_genetic_distance": mean_consecutive_distance(realised),
    }


def search_stats(
    curriculum: Sequence[Genome] = (),
    realised: Sequence[Genome] = (),
    genes_used: Sequence[int] | None = None,
    *,
    iterations: int = 0,
    episodes: int = 0,
    env_steps: int = 0,
    failures_found: int = 0,
    population_failure_rates: Sequence[float] = (),
    seconds: float = 0.0,
    extra: dict[str, float] | None = None,
    bred_share: float = 0.0,
) -> SearchStats:
    """The one way every method builds its `SearchStats`; no argument: an epoch without a
    search (``base``, the adversarial methods). The curriculum figures are computed on the
    realised scenarios; a search that does not roll its curriculum out leaves ``realised``
    empty and `with_realised` fills them in.

    Args:
        curriculum: the curriculum's genomes.
        realised: their realised scenarios (empty: no curriculum figures beyond the genome length).
        genes_used: per scenario, how many of its own genes it consumed (see `curriculum_stats`).
        iterations: the search's iterations.
        episodes: the episodes it played.
        env_steps: the environment steps it took.
        failures_found: the failures it found.
        population_failure_rates: each iteration's share of failing scenarios.
        seconds: its wall-clock time.
        extra: method-specific figures (None: none).
        bred_share: share of the curriculum found in bred populations.
    """
    figures = {
        "mean_genome_length": float(np.mean([len(g) for g in curriculum])) if curriculum else 0.0,
        "curriculum_genetic_distance": 0.0,
    }
    if realised:
        figures.update(curriculum_stats(curriculum, realised, genes_used))
    return SearchStats(
        iterations=iterations,
        episodes=episodes,
        env_steps=env_steps,
        failures_found=failures_found,
        curriculum_size=len(curriculum),
        population_failure_rates=list(population_failure_rates),
        seconds=seconds,
        extra=extra or {},
        bred_share=bred_share,
        curriculum_lineages=lineage_count(curriculum),
        **figures,
    )


def one_shot_stats(
    curriculum: list[Genome],
    results: list[EpisodeResult],
    env_steps: int,
    seconds: float,
    extra: dict[str, float],
) -> SearchStats:
    """Stats of a one-shot search (SPDL, FPO): ``results`` are its rollouts.

    Args:
        curriculum: the curriculum's genomes.
        results: the search's rollouts.
        env_steps: the environment steps they took.
        seconds: the search's wall-clock time.
        extra: method-specific figures.
    """
    failures = sum(r.failed for r in results)
    return search_stats(
        curriculum,
        iterations=1 if results else 0,
        episodes=len(results),
        env_steps=env_steps,
        failures_found=failures,
        population_failure_rates=[failures / len(results)] if results else [],
        seconds=seconds,
        extra=extra,
    )


def with_realised(result: CurriculumResult, benchmark: str) -> CurriculumResult:
    """``result`` with its realised scenarios and the stats computed on them.

    The GA records them from its rollouts; the other searches' curricula are realised here
    (each benchmark draws its whole scenario at reset).

    Args:
        result: a search's curriculum (returned as it is where it has its realised scenarios, or no
            genomes).
        benchmark: the benchmark that realises them.
    """
    if result.realised or not result.genomes:
        return result
    sampler = ScenarioSampler(benchmark)
    try:
        used, realised = [], []
        for genome in result.genomes:
            realised.append(sampler.realise(genome))
            used.append(sampler.genes_used)
    finally:
        sampler.close()
    stats = result.stats.model_copy(update=curriculum_stats(result.genomes, realised, used))
    return replace(result, realised=realised, stats=stats)
