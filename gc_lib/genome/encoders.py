"""Fixed-length scenario encoders, for the baselines that need one (FPO, SPDL, POET).

The paper: "For FPO and SPDL, we engineered a fixed-length encoder where the range of the
numbers coming out of the random number generator was defined." Here a context is a vector of
``length`` uniform quantiles in [0, 1] — the same genes GC uses, but always exactly ``length``
of them — so every context is a genome (`FixedLengthEncoder.genome`) and the benchmark's stock
distribution is the uniform distribution on [0, 1]^length. Each encoder also names groups of
genes and their *easy* end (e.g. a failure at the last possible step, at full power; flat
terrain, no initial push), which the curricula start from.

BipedalWalkerHardcore's course needs 51–76 draws (2000 random courses); its encoder has 80 genes
(a longer course draws the rest from the seed) and a single group whose easy end, all genes 0,
is the shortest segments and the smallest stumps, stairs and pits. Its genes have no fixed
meaning by position (what a gene decides depends on the obstacles before it): this is exactly
the limitation of fixed-length encodings the paper argues against.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from schemas import Genome

LAST_QUANTILE = float(np.nextafter(1.0, 0.0))


@dataclass(frozen=True)
class GeneGroup:
    """Genes that vary together, and the quantile at their easy end (None: no easy end)."""

    name: str
    indices: tuple[int, ...]
    easy: float | None


@dataclass(frozen=True)
class FixedLengthEncoder:
    benchmark: str
    length: int
    groups: tuple[GeneGroup, ...]
    performance_threshold: float
    """Return above which a scenario counts as mastered (POET's and SPDL's lower threshold)."""
    reward_range: tuple[float, float]
    """POET's minimal criterion: a child env is admitted if its score lies in this range."""

    def genome(self, context: np.ndarray, seed: int) -> Genome:
        """The genome of a context (clipped into [0, 1)).

        Args:
            context: ``length`` quantiles (values outside [0, 1) are clipped).
            seed: the genome's seed (its fallback stream, should the benchmark draw past the genes).
        """
        genes = np.clip(np.asarray(context, dtype=np.float64), 0.0, LAST_QUANTILE)
        return Genome(benchmark=self.benchmark, seed=seed, genes=tuple(genes.tolist()))  # type: ignore[arg-type]

    def easy_context(self) -> np.ndarray:
        """Every gene at its group's easy end (0.5, the middle, where a group has none)."""
        context = np.full(self.length, 0.5)
        for group in self.groups:
            if group.easy is not None:
                context[list(group.indices)] = group.easy
        return context

    def interpolate(self, difficulty: np.ndarray, uniform: np.ndarray) -> np.ndarray:
        """A context per group difficulty in [0, 1]: ``easy + d · (u - easy)`` (u ~ U[0, 1)).

        Difficulty 0 is the easy end, 1 the stock distribution; groups without an easy end
        are always drawn from the stock distribution.

        Args:
            difficulty: one difficulty in [0, 1] per group, in ``groups``' order.
            uniform: a stock context (``length`` quantiles ``u``), the values at difficulty 1.
        """
        context = np.array(uniform, dtype=np.float64, copy=True)
        for d, group in zip(difficulty, self.groups, strict=True):
            if group.easy is not None:
                idx = list(group.indices)
                context[idx] = group.easy + float(d) * (uniform[idx] - group.easy)
        return context


def _groups(*spec: tuple[str, range, float | None]) -> tuple[GeneGroup, ...]:
    return tuple(GeneGroup(name, tuple(r), easy) for name, r, easy in spec)


ENCODERS: dict[str, FixedLengthEncoder] = {
    "lunar-lander": FixedLengthEncoder(
        "lunar-lander",
        17,
        _groups(
            ("terrain", range(0, 12), 0.5),  # 0.5: every height at the pad's: flat ground
            ("initial_push", range(12, 14), 0.5),  # 0.5: no push
            ("failure_step", range(14, 15), LAST_QUANTILE),  # the latest failure
            ("failure_motor", range(15, 16), None),
            ("failure_severity", range(16, 17), LAST_QUANTILE),  # full power
        ),
        performance_threshold=100.0,
        reward_range=(100.0, 250.0),
    ),
    "bipedal-walker-hardcore": FixedLengthEncoder(
        "bipedal-walker-hardcore",
        80,
        _groups(("course", range(0, 80), 0.0)),
        performance_threshold=50.0,
        reward_range=(50.0, 300.0),
    ),
    "bipedal-walker-system": FixedLengthEncoder(
        "bipedal-walker-system",
        3,
        _groups(
            ("failure_step", range(0, 1), LAST_QUANTILE),
            ("failure_servo", range(1, 2), None),
            ("failure_severity", range(2, 3), LAST_QUANTILE),
        ),
        performance_threshold=50.0,
        reward_range=(50.0, 300.0),
    ),
    "hopper": FixedLengthEncoder(
        "hopper",
        15,
        _groups(
            ("initial_state_noise", range(0, 12), 0.5),  # 0.5: no noise
            ("failure_step", range(12, 13), LAST_QUANTILE),
            ("failure_joint", range(13, 14), None),
            ("failure_severity", range(14, 15), LAST_QUANTILE),
        ),
        performance_threshold=1000.0,
        reward_range=(1000.0, 2000.0),
    ),
    "walker": FixedLengthEncoder(
        "walker",
        21,
        _groups(
            ("initial_state_noise", range(0, 18), 0.5),
            ("failure_step", range(18, 19), LAST_QUANTILE),
            ("failure_joint", range(19, 20), None),
            ("failure_severity", range(20, 21), LAST_QUANTILE),
        ),
        performance_threshold=1000.0,
        reward_range=(1000.0, 2000.0),
    ),
}


def encoder(benchmark: str) -> FixedLengthEncoder:
    """The fixed-length encoder of ``benchmark`` (KeyError where it has none).

    Args:
        benchmark: a benchmark's name, a key of `ENCODERS`.
    """
    return ENCODERS[benchmark]
