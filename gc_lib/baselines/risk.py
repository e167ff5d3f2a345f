"""RARARL's risk-sensitive agents: an ensemble of critics, and exploration by risk.

Pan, Seita, Gao & Canny (2019), "Risk Averse Robust Adversarial Reinforcement Learning": risk is
the variance of Q across an ensemble, ``Var_k Q_k(s, a)``. The protagonist acts risk-averse,
maximising ``mean_k Q_k(s, a) - λ Var_k Q_k(s, a)``; the adversary acts risk-seeking with
``+ λ Var`` (λ = 0.1 for both in the paper). They take turns: the protagonist acts ξ steps,
then the adversary takes full control for one (the paper's schedule m = 10, n = 1; our
reference paper tuned ξ ∈ {1, 5, 10, 20} and selected 10).

Simplified from the source, which used bootstrapped DQN heads over 9 discrete actions: here
the ensemble is SB3's critic set (``n_critics = K``, SAC / TD3 take the minimum over all of them
for their targets), and the continuous "argmax over actions" is over ``candidates`` actions
sampled from the actor (SAC's stochastic policy; TD3's deterministic action plus its Gaussian
exploration noise). Risk shapes only exploration, as in the paper; deterministic actions (and
so evaluation) are the actor's own.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from stable_baselines3 import SAC, TD3


class _RiskSensitive:
    """Mixin for an SB3 off-policy algorithm: stochastic ``predict`` picks by risk."""

    risk_sign: float = -1.0
    risk_weight: float = 0.1
    candidates: int = 8
    candidate_noise: float = 0.1

    def configure_risk(self, sign: float, weight: float, candidates: int = 8) -> None:
        self.risk_sign = float(sign)
        self.risk_weight = float(weight)
        self.candidates = int(candidates)

    def _candidate_actions(self, obs: torch.Tensor) -> torch.Tensor:
        raise NotImplementedError

    def risk_scores(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """``mean_k Q_k + sign · λ · Var_k Q_k`` for each (candidate, observation)."""
        q = torch.stack(
            [torch.cat(self.critic(obs, a), dim=1) for a in actions]  # type: ignore[attr-defined]
        )  # (candidates, batch, K)
        return q.mean(-1) + self.risk_sign * self.risk_weight * q.var(-1, unbiased=False)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, Any]:
        if deterministic:
            return super().predict(observation, state, episode_start, True)  # type: ignore[misc]
        policy = self.policy  # type: ignore[attr-defined]
        obs, vectorized = policy.obs_to_tensor(observation)
        with torch.no_grad():
            actions = self._candidate_actions(obs)  # (candidates, batch, act_dim), in [-1, 1]
            best = self.risk_scores(obs, actions).argmax(0)  # (batch,)
            chosen = actions[best, torch.arange(actions.shape[1])]
        chosen_np = policy.unscale_action(chosen.cpu().numpy())
        if not vectorized:
            chosen_np = chosen_np[0]
        return chosen_np, state


class RiskSAC(_RiskSensitive, SAC):
    """SAC with risk-sensitive exploration over its critic ensemble."""

    def _candidate_actions(self, obs: torch.Tensor) -> torch.Tensor:
        return torch.stack([self.actor(obs, deterministic=False) for _ in range(self.candidates)])


class RiskTD3(_RiskSensitive, TD3):
    """TD3 with risk-sensitive exploration over its critic ensemble."""

    def _candidate_actions(self, obs: torch.Tensor) -> torch.Tensor:
        mean = self.actor(obs)
        noise = torch.randn((self.candidates - 1, *mean.shape)) * self.candidate_noise
        return torch.cat([mean[None], (mean[None] + noise).clamp(-1.0, 1.0)])


RISK_ALGORITHMS: dict[str, type] = {"sac": RiskSAC, "td3": RiskTD3}
