"""FPO: fingerprint policy optimisation (Paul, Osborne & Whiteson 2019), simplified.

FPO uses Bayesian optimisation to choose ψ, the parameters of the distribution of environment
variables that the next policy update trains on, so as to maximise the policy's expected
return on the TRUE distribution after that update. The Gaussian process models the return
after the update as a function of ψ and of a low-dimensional "fingerprint" of the current
policy, and ψ is chosen by an upper-confidence-bound acquisition with the fingerprint fixed.

Here (per epoch):

- ψ ∈ [0, 1]^G is a difficulty per gene group of the fixed-length encoder
  (`gc_lib.genome.encoders`): training scenarios draw each group's genes between its easy
  end (ψ = 0) and the stock distribution (ψ = 1); groups without an easy end always follow
  the stock distribution;
- the true-distribution return ``J`` is the mean return of the frozen deterministic policy on a
  fixed validation set of random scenarios (seeds disjoint from the test set);
- the fingerprint is an *action fingerprint*: the policy's mean deterministic action over the
  initial observations of the first 16 validation scenarios;
- the GP (BoTorch ``SingleTaskGP``) regresses the improvement ``J(π_{k+1}) - J(π_k)`` on
  ``(ψ_k, fingerprint(π_k))``; ψ maximises UCB (β = 2) with the fingerprint fixed; the first two
  epochs use random ψ (the initial design).

Simplified from the source: the base update is an SB3 SAC / TD3 epoch, not one policy-gradient
step; the improvement (not the post-update return itself) is modelled, which removes the
policy's current level from the GP's job; FITBO is not offered.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from gc_lib.ga.stats import one_shot_stats
from gc_lib.genome.encoders import encoder
from gc_lib.genome.seeding import genome_seed, stream
from gc_lib.rl.interface import CurriculumRequest, CurriculumResult
from gc_lib.rl.scenarios import validation_scenarios

PROBE_SCENARIOS = 16
UCB_BETA = 2.0
INITIAL_DESIGN = 2


@dataclass
class FPOState:
    """Observations ``(ψ, fingerprint, improvement)`` and the pending choice."""

    observations: list[dict[str, Any]] = field(default_factory=list)
    last: dict[str, Any] | None = None

    def to_dict(self) -> dict[str, Any]:
        return {"observations": self.observations, "last": self.last}

    @classmethod
    def from_dict(cls, data: dict[str, Any] | None) -> FPOState:
        """The state as `to_dict` wrote it (None or empty: a fresh state).

        Args:
            data: a `to_dict` record, or None.
        """
        if not data:
            return cls()
        return cls(observations=list(data["observations"]), last=data.get("last"))

    def record(self, validation_return: float) -> None:
        """Close the pending observation with the return reached after training on it.

        Args:
            validation_return: ``J`` after training on the pending ψ.
        """
        if self.last is not None:
            self.observations.append(
                {
                    "psi": self.last["psi"],
                    "fingerprint": self.last["fingerprint"],
                    "improvement": validation_return - self.last["validation_return"],
                }
            )


def propose(
    state: FPOState, fingerprint: np.ndarray, dims: int, rng: np.random.Generator
) -> np.ndarray:
    """The next ψ: random for the initial design, else argmax UCB with the fingerprint fixed.

    Args:
        state: the GP's observations so far.
        fingerprint: the current policy's action fingerprint.
        dims: how many groups ψ has (those with an easy end).
        rng: the random ψ of the initial design, and torch's seed for the GP's fit.
    """
    if len(state.observations) < INITIAL_DESIGN:
        return rng.uniform(0.0, 1.0, size=dims)
    # here: botorch and gpytorch take seconds to import, and only FPO's proposals need them
    from botorch.acquisition import UpperConfidenceBound
    from botorch.fit import fit_gpytorch_mll
    from botorch.models import SingleTaskGP
    from botorch.models.transforms import Standardize
    from botorch.optim import optimize_acqf
    from gpytorch.mlls import ExactMarginalLogLikelihood

    torch.manual_seed(int(rng.integers(2**31 - 1)))
    fp_scaled = (np.clip(fingerprint, -1.0, 1.0) + 1.0) / 2.0  # actions in [-1, 1] -> [0, 1]
    x = [
        np.concatenate([o["psi"], (np.clip(o["fingerprint"], -1, 1) + 1) / 2])
        for o in state.observations
    ]
    train_x = torch.tensor(np.array(x), dtype=torch.float64)
    train_y = torch.tensor([[o["improvement"]] for o in state.observations], dtype=torch.float64)
    model = SingleTaskGP(train_x, train_y, outcome_transform=Standardize(m=1))
    fit_gpytorch_mll(ExactMarginalLogLikelihood(model.likelihood, model))
    width = dims + len(fp_scaled)
    bounds = torch.stack([torch.zeros(width), torch.ones(width)]).to(torch.float64)
    fixed = {dims + i: float(v) for i, v in enumerate(fp_scaled)}
    candidate, _ = optimize_acqf(
        UpperConfidenceBound(model, beta=UCB_BETA),
        bounds=bounds,
        q=1,
        num_restarts=4,
        raw_samples=64,
        fixed_features=fixed,
    )
    return candidate[0, :dims].detach().numpy().clip(0.0, 1.0)


def fpo_curriculum(request: CurriculumRequest) -> CurriculumResult:
    """The ``fpo`` method's epoch: score the last ψ, choose the next by BO, sample from it.

    Args:
        request: the epoch's request (see `gc_lib.methods.method.Method.curriculum`).
    """
    config, pool = request.config, request.pool
    start, steps_before = time.perf_counter(), pool.env_steps
    enc = encoder(config.benchmark)
    tunable = [i for i, g in enumerate(enc.groups) if g.easy is not None]
    rng = stream(config.seed, "ga", request.epoch)
    validation = validation_scenarios(config.benchmark, config.seed, config.ga.population_size)
    results = pool.run(validation, request.policy)
    validation_return = float(np.mean([r.reward for r in results]))
    probes = np.stack(
        [pool.envs[0].reset(options={"genome": g})[0] for g in validation[:PROBE_SCENARIOS]]
    )
    fingerprint = np.asarray(request.policy(probes)).mean(axis=0)
    state = FPOState.from_dict(request.state)
    state.record(validation_return)
    psi = propose(state, fingerprint, len(tunable), rng)
    state.last = {
        "psi": psi.tolist(),
        "fingerprint": fingerprint.tolist(),
        "validation_return": validation_return,
    }
    difficulty = np.zeros(len(enc.groups))
    difficulty[tunable] = psi
    curriculum = [
        enc.genome(enc.interpolate(difficulty, rng.random(enc.length)), genome_seed(rng))
        for _ in range(config.ga.curriculum_size)
    ]
    extra = {
        "validation_return": validation_return,
        "psi_mean": float(psi.mean()),
        "gp_observations": float(len(state.observations)),
    }
    stats = one_shot_stats(
        curriculum, results, pool.env_steps - steps_before, time.perf_counter() - start, extra
    )
    return CurriculumResult(curriculum, stats, state=state.to_dict())
