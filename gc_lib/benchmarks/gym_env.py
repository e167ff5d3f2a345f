"""Any gymnasium environment as a scenario environment: the scenario is what it draws from
``self.np_random`` — no encoder.

`GymScenarioEnv` makes the environment with ``gymnasium.make`` and, while the environment's
own ``reset`` runs (and during the steps the user declares, ``scenario_steps``), puts a
`gc_lib.genome.tape.TapeGenerator` in place of its ``np_random``: every draw takes the genome's next
gene (a quantile) and maps it into that draw's range, falling back to the genome seed's stream
when the genes run out. Between those moments ``np_random`` is the seed's per-step noise
stream. So, with no change to the environment's code:

- the empty genome with seed ``s`` draws exactly what ``reset(seed=s)`` draws, bit for bit, for
  environments whose scenario draws are ``uniform`` / ``random`` (``integers``, ``choice`` and
  ``normal`` follow the stock distribution, through the quantile's bin or inverse CDF, but not
  the stock numbers);
- a random genome is a scenario from the stock distribution;
- a recorded genome (`recorded_genome`) replays its episode exactly.

When the episode ends, ``info`` carries ``failure`` and ``outcome`` as the `FailureSpec` says,
like the built-in benchmarks. A draw the tape does not support fails loudly, naming the method
and the environment.
"""

from __future__ import annotations

import importlib
import inspect
import os
import sys
from collections.abc import Callable, Sequence
from types import ModuleType
from typing import Any

import gymnasium as gym
import numpy as np

from gc_lib.benchmarks.scenario_env import ScenarioMixin
from gc_lib.genome.tape import GeneTape, TapeGenerator, noise_stream
from schemas import Genome
from schemas.config import FailureSpec

FailureFunction = Callable[..., bool]
PREDICATE_ARGUMENTS = ("info", "episode_return", "terminated", "truncated", "length")
"""The keyword arguments a failure function is called with at the end of each episode (it
may take ``**kwargs`` for those it does not use)."""


def import_user_module(name: str) -> ModuleType:
    """Import a user's module (of ``module:EnvId`` or ``function=module:fn``); one that is not
    importable as installed is looked for in the working directory too, as ``python -m``
    would, without putting that directory ahead of installed packages for anything else.

    Args:
        name: the module's dotted name.
    """
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as error:
        if error.name is None or not name.startswith(error.name):
            raise  # the module exists; something it imports is missing
    cwd = os.getcwd()
    sys.path.insert(0, cwd)
    try:
        return importlib.import_module(name)
    finally:
        sys.path.remove(cwd)


def load_function(path: str) -> FailureFunction:
    """``package.module:function`` → the function; `ValueError` in one line if it is not.

    Args:
        path: ``package.module:function``, a failure predicate taking the keyword arguments
            `PREDICATE_ARGUMENTS`.
    """
    module_name, _, name = path.partition(":")
    try:
        function = getattr(import_user_module(module_name), name)
    except (ImportError, AttributeError) as error:
        raise ValueError(f"env.failure.function: cannot import {path} ({error})") from None
    if not callable(function):
        raise ValueError(f"env.failure.function: {path} is not callable")
    try:
        inspect.signature(function).bind(**{name: None for name in PREDICATE_ARGUMENTS})
    except TypeError as error:
        wanted = ", ".join(PREDICATE_ARGUMENTS)
        raise ValueError(
            f"env.failure.function: {path} cannot be called as a failure predicate with the "
            f"keyword arguments {wanted} ({error})"
        ) from None
    except ValueError:  # a builtin without a signature: called as it is
        pass
    return function


class GymScenarioEnv(gym.Wrapper):
    """A registered gymnasium environment whose ``np_random`` draws are the scenario.

    Args:
        env_id: a registered gymnasium id (``module:EnvId`` imports ``module`` first, from the
            working directory if need be).
        render_mode: gymnasium's render mode (None: no rendering).
        max_episode_steps: the time limit (None: the environment's registered one).
        failure: the failure rule (None: the default `FailureSpec`).
        scenario_steps: the steps (0 the first) whose draws are scenario draws too, from the tape.
    """

    def __init__(
        self,
        env_id: str,
        render_mode: str | None = None,
        max_episode_steps: int | None = None,
        failure: FailureSpec | None = None,
        scenario_steps: Sequence[int] = (),
    ) -> None:
        kwargs: dict[str, Any] = {"render_mode": render_mode}
        if max_episode_steps is not None:
            kwargs["max_episode_steps"] = max_episode_steps
        try:
            if ":" in env_id:  # gymnasium imports it too; this finds it in the working directory
                import_user_module(env_id.partition(":")[0])
            env = gym.make(env_id, **kwargs)
        except gym.error.Error as error:
            raise ValueError(f"env_id: cannot make {env_id!r} ({error})") from None
        except ImportError as error:  # the module of ``module:Id`` (or one it imports)
            module, cause = env_id.partition(":")[0], error.__cause__ or error
            raise ValueError(
                f"env_id: cannot import {module!r} for {env_id!r} ({cause}); run from the "
                "directory that holds it, or install its package"
            ) from None
        super().__init__(env)
        self.benchmark_id = env_id
        self.failure_spec = failure or FailureSpec()
        self._function = (
            load_function(self.failure_spec.function) if self.failure_spec.function else None
        )
        self.scenario_steps = frozenset(scenario_steps)
        self.max_episode_steps = env.spec.max_episode_steps if env.spec else None
        self.tape = GeneTape((), 0)
        self._noise = noise_stream(0)
        self.genome = Genome(benchmark=env_id, seed=0)
        self._seed_source = np.random.default_rng()
        self._t = 0
        self._return = 0.0

    _resolve_genome = ScenarioMixin._resolve_genome  # the same genome / seed rules

    def _draw_scenario(self) -> None:
        self.env.unwrapped.np_random = TapeGenerator(self.tape, owner=self.benchmark_id)  # type: ignore[assignment]

    def _draw_noise(self) -> None:
        """Back to the episode's per-step noise stream, where it left off."""
        self.env.unwrapped.np_random = self._noise

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """The environment's reset, its draws from the genome (gymnasium's ``Env.reset``).

        Args:
            seed: with no genome, plays the empty genome of this seed (None: a fresh seed); with
                one, it only reseeds the draw of later fresh seeds (as `ScenarioMixin.reset`).
            options: ``{"genome": genome}`` (a `Genome` or its dict) plays that scenario; its
                benchmark must be this environment's id (ValueError).
        """
        self.genome = self._resolve_genome(seed, options)
        self.tape = GeneTape(self.genome.genes, self.genome.seed)
        self._noise = noise_stream(self.genome.seed)
        self._draw_scenario()
        try:
            obs, info = self.env.reset()  # no seed: the environment must not reseed itself
        finally:
            self._draw_noise()
        self._t = 0
        self._return = 0.0
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """The environment's step (its draws from the tape on a scenario step), with ``failure`` and
        ``outcome`` in the info at the episode's end (gymnasium's ``Env.step``).

        Args:
            action: the policy's action.
        """
        scenario_step = self._t in self.scenario_steps
        if scenario_step:
            self._draw_scenario()
        try:
            obs, reward, terminated, truncated, info = self.env.step(action)
        finally:
            if scenario_step:
                self._draw_noise()
        self._t += 1
        self._return += float(reward)
        if terminated or truncated:
            failed, outcome = self._judge(bool(terminated), bool(truncated), info)
            info = {**info, "failure": failed, "outcome": outcome}
        return obs, float(reward), bool(terminated), bool(truncated), info

    def _judge(self, terminated: bool, truncated: bool, info: dict[str, Any]) -> tuple[bool, str]:
        spec = self.failure_spec
        if spec.kind == "terminated":
            failed, reason = terminated, "terminated"
        elif spec.kind == "return_below":
            assert spec.threshold is not None
            failed, reason = self._return < spec.threshold, "low_return"
        elif spec.kind == "info_key":
            assert spec.key is not None
            failed, reason = bool(info.get(spec.key)), spec.key
        else:
            assert self._function is not None
            failed = bool(
                self._function(
                    info=info,
                    episode_return=self._return,
                    terminated=terminated,
                    truncated=truncated,
                    length=self._t,
                )
            )
            reason = "function"
        if failed:
            return True, reason
        if truncated and not terminated:
            return spec.timeout == "failure", "timeout"
        return False, "succeeded"

    def recorded_genome(self) -> Genome:
        """The realised scenario so far: one gene per draw, replaying exactly."""
        return self.genome.with_genes(self.tape.recorded())


def terminated_episodes(env: gym.Env, episodes: int = 4, seed: int = 0) -> int:
    """How many of ``episodes`` episodes of uniformly random actions the environment ended by
    termination (the rest by its time limit): 0 says that the default failure rule
    ("terminated") may never see a failure in it, e.g. Pendulum, which only times out.

    Args:
        env: The environment, with a time limit (a gymnasium environment's own, or
            ``env.max_episode_steps``), so that every episode ends.
        episodes: Episodes to play.
        seed: Seeds the resets and the action space's sampling.
    """
    env.action_space.seed(seed)
    ended = 0
    for episode in range(episodes):
        env.reset(seed=seed + episode)
        while True:
            _, _, terminated, truncated, _ = env.step(env.action_space.sample())
            if terminated or truncated:
                ended += int(terminated)
                break
    return ended
