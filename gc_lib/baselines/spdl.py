"""SPDL: self-paced deep RL (Klink et al. 2020), over a fixed-length scenario encoding.

The training scenarios are contexts drawn from a Gaussian ``p`` over the encoder's quantile
space (`gc_lib.genome.encoders`), started at the benchmark's easy end and moved, epoch by epoch,
towards the target: the stock distribution, here its moment-matched Gaussian
``N(0.5, 1/12)`` per gene. Each update evaluates the frozen policy on ``K`` contexts drawn from
the current ``p_old`` and then, as the authors' ``SelfPacedTeacherV2`` (the version with a
performance constraint):

- if the importance-weighted expected return ``E_p[R] >= V_LB``: minimise ``KL(p || target)``
  subject to ``E_p[R] >= V_LB`` and ``KL(p || p_old) <= epsilon``;
- otherwise: maximise ``E_p[R]`` subject to ``KL(p || p_old) <= epsilon``.

Simplified from the source: a diagonal (not full) covariance; episode returns of the frozen
deterministic policy instead of the learner's value function; SciPy's SLSQP, followed by a
backtracking step that guarantees the KL bound; contexts are clipped into [0, 1) when turned
into genomes, so the target is the stock distribution only up to that clipping.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import minimize

from gc_lib.ga.stats import one_shot_stats
from gc_lib.genome.encoders import encoder
from gc_lib.genome.seeding import genome_seed, stream
from gc_lib.rl.interface import CurriculumRequest, CurriculumResult
from gc_lib.rl.rollout import EpisodeResult

TARGET_STD = math.sqrt(1.0 / 12.0)
MIN_STD = 1e-3


@dataclass(frozen=True)
class DiagonalGaussian:
    mean: np.ndarray
    std: np.ndarray

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` contexts drawn from the distribution, one row each.

        Args:
            rng: the draw's random stream.
            n: how many.
        """
        return self.mean + self.std * rng.standard_normal((n, len(self.mean)))

    def log_prob(self, x: np.ndarray) -> np.ndarray:
        """The log density of each context (the last axis).

        Args:
            x: contexts, one row each.
        """
        z = (x - self.mean) / self.std
        return -0.5 * np.sum(z**2 + np.log(2 * np.pi * self.std**2), axis=-1)

    def kl(self, other: DiagonalGaussian) -> float:
        """``KL(self || other)``, in closed form.

        Args:
            other: a Gaussian of the same dimension.
        """
        ratio = (self.std / other.std) ** 2
        diff = ((self.mean - other.mean) / other.std) ** 2
        return float(0.5 * np.sum(ratio + diff - 1.0 - np.log(ratio)))

    def to_dict(self) -> dict[str, list[float]]:
        return {"mean": self.mean.tolist(), "std": self.std.tolist()}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> DiagonalGaussian:
        """The distribution `to_dict` wrote.

        Args:
            data: a `to_dict` record.
        """
        return cls(np.asarray(data["mean"], dtype=float), np.asarray(data["std"], dtype=float))

    def _theta(self) -> np.ndarray:
        return np.concatenate([self.mean, np.log(self.std)])

    @classmethod
    def _from_theta(cls, theta: np.ndarray) -> DiagonalGaussian:
        d = len(theta) // 2
        return cls(theta[:d].copy(), np.maximum(np.exp(theta[d:]), MIN_STD))


def target_distribution(length: int) -> DiagonalGaussian:
    """The stock distribution's moment-matched Gaussian: N(0.5, 1/12) per gene.

    Args:
        length: the encoder's genes.
    """
    return DiagonalGaussian(np.full(length, 0.5), np.full(length, TARGET_STD))


def initial_distribution(
    easy: np.ndarray, has_easy: np.ndarray, std: float = 0.05
) -> DiagonalGaussian:
    """Concentrated at the easy end where there is one, the target's marginal elsewhere.

    Args:
        easy: the easy context (`gc_lib.genome.encoders.FixedLengthEncoder.easy_context`).
        has_easy: per gene, whether its group has an easy end.
        std: the standard deviation at the easy end.
    """
    mean = np.where(has_easy, easy, 0.5)
    return DiagonalGaussian(mean, np.where(has_easy, std, TARGET_STD))


@dataclass(frozen=True)
class SPDLUpdate:
    distribution: DiagonalGaussian
    mode: str
    """``"approach_target"`` (performance reached) or ``"improve_performance"``."""
    expected_return: float
    kl_step: float
    kl_to_target: float


def spdl_update(
    old: DiagonalGaussian,
    target: DiagonalGaussian,
    contexts: np.ndarray,
    returns: np.ndarray,
    threshold: float,
    epsilon: float,
) -> SPDLUpdate:
    """One SPDL step from ``old`` given the returns of ``contexts`` drawn from it.

    Args:
        old: the current distribution ``p_old``.
        target: the target distribution.
        contexts: the contexts drawn from ``old``, one row each.
        returns: their episodes' returns.
        threshold: ``V_LB``, the return the performance constraint asks for.
        epsilon: the KL bound of one step.
    """
    returns = np.asarray(returns, dtype=float)
    log_old = old.log_prob(contexts)

    def expected_return(theta: np.ndarray) -> float:
        log_ratio = DiagonalGaussian._from_theta(theta).log_prob(contexts) - log_old
        weights = np.exp(np.minimum(log_ratio, 50.0))
        return float(np.mean(weights * returns))

    def kl_step(theta: np.ndarray) -> float:
        return DiagonalGaussian._from_theta(theta).kl(old)

    theta_old = old._theta()
    trust = {"type": "ineq", "fun": lambda th: epsilon - kl_step(th)}
    if float(np.mean(returns)) >= threshold:
        mode = "approach_target"
        objective = lambda th: DiagonalGaussian._from_theta(th).kl(target)  # noqa: E731
        constraints = [trust, {"type": "ineq", "fun": lambda th: expected_return(th) - threshold}]
    else:
        mode = "improve_performance"
        scale = max(1.0, float(np.abs(returns).mean()))
        objective = lambda th: -expected_return(th) / scale  # noqa: E731
        constraints = [trust]
    d = len(old.mean)
    bounds = [(-1.0, 2.0)] * d + [(math.log(MIN_STD), 0.0)] * d  # means near [0, 1], std <= 1
    with np.errstate(all="ignore"):
        result = minimize(
            objective, theta_old, method="SLSQP", bounds=bounds, constraints=constraints
        )
    theta = result.x if np.all(np.isfinite(result.x)) else theta_old
    # Backtrack towards the old distribution until the trust region holds, whatever SLSQP did.
    step = 1.0
    while kl_step(theta_old + step * (theta - theta_old)) > epsilon and step > 1e-6:
        step *= 0.5
    if kl_step(theta_old + step * (theta - theta_old)) > epsilon:
        step = 0.0
    new = DiagonalGaussian._from_theta(theta_old + step * (theta - theta_old))
    return SPDLUpdate(
        distribution=new,
        mode=mode,
        expected_return=expected_return(new._theta()),
        kl_step=new.kl(old),
        kl_to_target=new.kl(target),
    )


def spdl_curriculum(request: CurriculumRequest) -> CurriculumResult:
    """The ``spdl`` method's epoch: update the context distribution, then sample from it.

    Args:
        request: the epoch's request (see `gc_lib.methods.method.Method.curriculum`).
    """
    config, pool = request.config, request.pool
    start, steps_before = time.perf_counter(), pool.env_steps
    enc = encoder(config.benchmark)
    rng = stream(config.seed, "ga", request.epoch)
    has_easy = np.zeros(enc.length, dtype=bool)
    for group in enc.groups:
        has_easy[list(group.indices)] = group.easy is not None
    target = target_distribution(enc.length)
    if request.state:
        distribution = DiagonalGaussian.from_dict(request.state["distribution"])
    else:
        distribution = initial_distribution(enc.easy_context(), has_easy)
    results: list[EpisodeResult] = []
    extra: dict[str, float] = {}
    if request.epoch > 1:  # the untrained agent's returns would only say "everything is hard"
        contexts = distribution.sample(rng, config.ga.population_size)
        genomes = [enc.genome(c, genome_seed(rng)) for c in contexts]
        results = pool.run(genomes, request.policy)
        threshold = config.baselines.performance_threshold
        update = spdl_update(
            distribution,
            target,
            contexts,
            np.array([r.reward for r in results]),
            enc.performance_threshold if threshold is None else threshold,
            config.baselines.spdl_kl_bound,
        )
        distribution = update.distribution
        extra = {
            "expected_return": update.expected_return,
            "kl_step": update.kl_step,
            "approaching_target": float(update.mode == "approach_target"),
        }
    extra["kl_to_target"] = distribution.kl(target)
    extra["mean_std"] = float(distribution.std.mean())
    curriculum = [
        enc.genome(c, genome_seed(rng)) for c in distribution.sample(rng, config.ga.curriculum_size)
    ]
    stats = one_shot_stats(
        curriculum, results, pool.env_steps - steps_before, time.perf_counter() - start, extra
    )
    return CurriculumResult(curriculum, stats, state={"distribution": distribution.to_dict()})
