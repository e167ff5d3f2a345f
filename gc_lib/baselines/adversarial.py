"""Adversarial baselines: a second agent that tries to make the protagonist fail.

Four ways the adversary acts (``kind``):

- ``force`` (RARL, Pinto et al. 2017; RARARL, Pan et al. 2019): it applies an external force
  to the robot's main body (lander, hull or torso), up to ``alpha`` × the robot's weight in each
  of the forward and up directions;
- ``probabilistic`` (PR-MDP, Tessler et al. 2019): with probability ``alpha`` its action is
  executed instead of the protagonist's;
- ``noisy`` (NR-MDP, Tessler et al. 2019): the executed action is
  ``(1 - alpha) · a_protagonist + alpha · a_adversary``;
- ``turns`` (RARARL, Pan et al. 2019): the protagonist acts ``turn_interval`` steps, then the
  adversary takes full control for one; in its own training each adversary step is its turn
  followed by the protagonist's, with minus their summed reward (the paper's multi-step
  targets across the other player's turn).

The game is zero-sum: the adversary's reward is minus the protagonist's. Training alternates
within each epoch, as in RARL: the protagonist trains ``steps_per_epoch`` steps against the
frozen adversary, then the adversary trains ``steps_ratio × steps_per_epoch`` steps against the
frozen protagonist. Each player is an ordinary SB3 agent (the run's algorithm and
hyper-parameters) that sees the other as part of the environment; both keep their replay
buffers across epochs, and each stores its OWN action in its buffer.

Simplifications, compared with the sources:

- RARL used TRPO for both players and alternated ``N_iter`` times per iteration; here both are
  the run's off-policy agent (SAC / TD3) and alternate once per epoch.
- Action Robust DDPG (Tessler et al.) trains actor and adversary against one shared critic of
  the mixed action; here each player has its own critic and treats the other as environment,
  so the protagonist's critic learns the value of its own action under the mixture.
- RARARL (see `gc_lib.baselines.risk`) used ensembles of DQNs in a driving simulator.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from gc_lib.baselines.adversary_spec import AdversaryKind, AdversarySpec
from gc_lib.rl.policies import Policy
from schemas.config import RunConfig


def adversary_alpha(spec: AdversarySpec, config: RunConfig) -> float:
    """The configured adversary strength, or the paper's selected value for the method.

    Args:
        spec: the method's adversary (its ``default_alpha``).
        config: the run's configuration (``adversary.alpha``; None: the default).
    """
    return config.adversary.alpha if config.adversary.alpha is not None else spec.default_alpha


class AdversaryGame:
    """How the two players' actions become what the simulator receives, for one env.

    Args:
        env: the environment both players act in (for ``force``, a scenario env: its disturbance is
            set).
        kind: how the adversary acts (see the module docstring).
        alpha: its strength, in [0, 1] (ValueError outside).
        rng: decides ``probabilistic`` takeovers.
        turn_interval: the protagonist's steps between two of the adversary's
            (``turns``; at least 1).
    """

    def __init__(
        self,
        env: gym.Env,
        kind: AdversaryKind,
        alpha: float,
        rng: np.random.Generator,
        turn_interval: int = 10,
    ) -> None:
        if not 0.0 <= alpha <= 1.0:
            raise ValueError(f"alpha must lie in [0, 1], got {alpha}")
        if turn_interval < 1:
            raise ValueError(f"turn_interval must be >= 1, got {turn_interval}")
        self.env = env
        self.kind = kind
        self.alpha = alpha
        self.rng = rng
        self.turn_interval = turn_interval
        self.takeovers = 0
        self.steps = 0

    @property
    def adversary_space(self) -> gym.spaces.Box:
        if self.kind == "force":
            return gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        return self.env.action_space  # type: ignore[return-value]

    def executed_action(self, protagonist: np.ndarray, adversary: np.ndarray) -> np.ndarray:
        """The action stepped (and, for ``force``, the disturbance set on the scenario env).

        Args:
            protagonist: the protagonist's action.
            adversary: the adversary's action (clipped into [-1, 1]).
        """
        self.steps += 1
        protagonist = np.asarray(protagonist, dtype=np.float64)
        adversary = np.clip(np.asarray(adversary, dtype=np.float64), -1.0, 1.0)
        if self.kind == "force":
            scenario_env = self.env.unwrapped
            scenario_env.set_disturbance(self.alpha * scenario_env.body_weight() * adversary)
            return protagonist
        if self.kind == "probabilistic":
            if self.rng.random() < self.alpha:
                self.takeovers += 1
                return adversary
            return protagonist
        if self.kind == "turns":
            if self.steps % (self.turn_interval + 1) == 0:
                self.takeovers += 1
                return adversary
            return protagonist
        return (1.0 - self.alpha) * protagonist + self.alpha * adversary


class _Versus(gym.Wrapper):
    """Shared bookkeeping: remember the last observation for the frozen player."""

    def __init__(self, env: gym.Env, game: AdversaryGame, frozen: Policy) -> None:
        super().__init__(env)
        self.game = game
        self.frozen = frozen
        self._obs: np.ndarray | None = None

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._obs = obs
        return obs, info

    def _frozen_action(self) -> np.ndarray:
        return np.asarray(self.frozen(np.asarray(self._obs)[None, :]))[0]


class AgainstAdversary(_Versus):
    """The protagonist's environment: a frozen adversary acts every step."""

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """The protagonist's ``action``, played with the frozen adversary's
        (gymnasium's ``Env.step``).

        Args:
            action: the protagonist's action.
        """
        executed = self.game.executed_action(action, self._frozen_action())
        obs, reward, terminated, truncated, info = self.env.step(executed)
        self._obs = obs
        return obs, reward, terminated, truncated, info


class AsAdversary(_Versus):
    """The adversary's environment: a frozen protagonist acts; reward is minus its reward.

    Args:
        env: the environment both players act in.
        game: how their actions combine.
        frozen: the frozen protagonist.
    """

    def __init__(self, env: gym.Env, game: AdversaryGame, frozen: Policy) -> None:
        super().__init__(env, game, frozen)
        self.action_space = game.adversary_space

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """The adversary's ``action``, played with the frozen protagonist's
        (gymnasium's ``Env.step``); for ``turns``, its turn and then the protagonist's
        ``turn_interval`` steps. The reward is minus the protagonist's.

        Args:
            action: the adversary's action.
        """
        if self.game.kind == "turns":
            return self._turn(action)
        executed = self.game.executed_action(self._frozen_action(), action)
        obs, reward, terminated, truncated, info = self.env.step(executed)
        self._obs = obs
        return obs, -float(reward), terminated, truncated, info

    def _turn(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """The adversary's turn, then the protagonist's ``turn_interval`` steps."""
        self.game.takeovers += 1
        executed = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        obs, reward, terminated, truncated, info = self.env.step(executed)
        total = float(reward)
        for _ in range(self.game.turn_interval):
            if terminated or truncated:
                break
            self._obs = obs
            obs, reward, terminated, truncated, info = self.env.step(self._frozen_action())
            total += float(reward)
        self._obs = obs
        return obs, -total, terminated, truncated, info
