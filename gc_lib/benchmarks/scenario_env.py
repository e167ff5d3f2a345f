"""What every scenario-encodable benchmark environment provides, whatever its simulator.

A scenario env is reset either with ``options={"genome": genome}`` (the GA, the curriculum,
the test set) or with a plain ``seed`` (then it plays the empty genome of that seed, i.e. the
stock environment's scenario for that seed). At the end of every episode ``info`` carries
``failure`` (bool) and ``outcome`` (a short string naming how the episode ended).

`ScenarioMixin` goes in front of a stock gymnasium environment class (``class
X(ScenarioMixin, StockEnv)``) and implements ``reset`` and ``step`` around the stock ones:

- ``reset`` points ``np_random`` at the gene tape (`_scenario_generator`) while the stock reset
  draws the scenario, then lets the subclass draw its own additions (`_draw_extra_scenario`,
  e.g. an actuator failure), then switches ``np_random`` to the per-step noise stream;
- ``step`` applies the subclass's action transform (`_transform_action`, e.g. a failed motor),
  counts the step against ``max_episode_steps`` and, when the episode ends, names its outcome
  (`_outcome`; a truncated episode is a ``timeout``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from gc_lib.genome.seeding import SEED_SPACE
from gc_lib.genome.tape import GeneTape, TapeGenerator, noise_stream
from schemas import Genome


@dataclass(frozen=True)
class ActuatorFailure:
    """From ``step`` on, actuator ``index`` delivers at most ``severity`` of its nominal power."""

    step: int
    index: int
    severity: float

    @classmethod
    def draw(
        cls,
        tape: GeneTape,
        step_range: tuple[int, int],
        actuators: int,
        severity: tuple[float, float],
    ) -> ActuatorFailure:
        """Three genes: the failure step, the actuator, the severity (in that order).

        Args:
            tape: the scenario's gene tape.
            step_range: the failure step's range, ``[low, high)``.
            actuators: how many actuators there are (the failed one is drawn in ``[0, actuators)``).
            severity: the severity's range, ``[low, high)``.
        """
        return cls(
            step=tape.integers(*step_range),
            index=tape.integers(0, actuators),
            severity=tape.uniform(*severity),
        )

    def info(self, what: str, names: tuple[str, ...]) -> dict[str, Any]:
        """Reset info: ``failure_step``, ``failure_<what>`` (a name), ``failure_severity``.

        Args:
            what: what an actuator is called (``motor``, ``servo``, ``joint``).
            names: the actuators' names, by index.
        """
        return {
            "failure_step": self.step,
            f"failure_{what}": names[self.index],
            "failure_severity": self.severity,
        }

    def cap(self, action: np.ndarray) -> np.ndarray:
        """``action`` with the failed actuator's magnitude capped at ``severity``.

        Args:
            action: the policy's action, one entry per actuator.
        """
        capped = np.array(action, dtype=np.float64, copy=True)
        value = capped[self.index]
        capped[self.index] = np.sign(value) * min(abs(value), self.severity)
        return capped


class ScenarioMixin:
    """Genome bookkeeping, scenario/noise streams, step budget and outcomes."""

    benchmark_id: str = ""
    tape: GeneTape
    genome: Genome
    max_episode_steps: int

    def _init_scenario(self, max_episode_steps: int) -> None:
        if max_episode_steps < 1:
            raise ValueError(f"max_episode_steps must be >= 1, got {max_episode_steps}")
        self.max_episode_steps = max_episode_steps
        self._seed_source = np.random.default_rng()
        self._drawing_scenario = False
        self._resetting = False
        self._scenario_rng: Any = None
        self._t = 0
        self._disturbance: np.ndarray | None = None
        self.tape = GeneTape((), 0)
        self.genome = Genome(benchmark=self.benchmark_id, seed=0)  # type: ignore[arg-type]

    # -- external disturbances (the RARL adversary's forces) ------------------------------
    def body_weight(self) -> float:
        """Weight (mass × gravity) of the robot: adversary forces are fractions of it."""
        raise NotImplementedError

    def set_disturbance(self, force: np.ndarray) -> None:
        """Apply ``force`` (x: forward, y: up, in newtons) to the main body during next step.

        Args:
            force: the force, ``(x, y)`` in newtons.
        """
        self._disturbance = np.asarray(force, dtype=np.float64)

    def _apply_force(self, force: np.ndarray) -> None:
        raise NotImplementedError

    def _clear_force(self) -> None:
        """Undo `_apply_force` after the step (Box2D clears forces itself)."""

    # -- hooks for subclasses -------------------------------------------------------------
    def _scenario_generator(self) -> Any:
        """What ``np_random`` is while the stock reset draws the scenario (default: the tape)."""
        return TapeGenerator(self.tape)

    def _draw_extra_scenario(self) -> dict[str, Any]:
        """Scenario draws beyond the stock ones (after them); returns reset-info entries."""
        return {}

    def _transform_action(self, action: np.ndarray, t: int) -> np.ndarray:
        """The action the simulator receives at step ``t`` (e.g. with a failed motor capped)."""
        return action

    def _terminated(self, obs: np.ndarray, terminated: bool, info: dict[str, Any]) -> bool:
        """Whether the episode ends here (default: the stock environment's verdict)."""
        return terminated

    def _outcome(self, obs: np.ndarray, terminated: bool, info: dict[str, Any]) -> str:
        """Name of how a terminated episode ended (``timeout`` is handled by the mixin)."""
        raise NotImplementedError

    SUCCESS_OUTCOMES: frozenset[str] = frozenset()
    """Outcomes that are not failures."""
    BUDGET_OUTCOME = "timeout"
    """Outcome of an episode that used up ``max_episode_steps`` (a failure unless a success)."""

    # -- genome handling ------------------------------------------------------------------
    def _resolve_genome(self, seed: int | None, options: dict[str, Any] | None) -> Genome:
        if seed is not None:
            self._seed_source = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(2,)))
        raw = (options or {}).get("genome")
        if raw is None:
            genome_seed = seed if seed is not None else int(self._seed_source.integers(SEED_SPACE))
            return Genome(benchmark=self.benchmark_id, seed=genome_seed)  # type: ignore[arg-type]
        genome = raw if isinstance(raw, Genome) else Genome.model_validate(raw)
        if genome.benchmark != self.benchmark_id:
            raise ValueError(
                f"genome is for benchmark {genome.benchmark!r}, this env is {self.benchmark_id!r}"
            )
        return genome

    @property
    def np_random(self) -> np.random.Generator:
        """The scenario tape while stock code draws the scenario, the noise stream otherwise."""
        if self._drawing_scenario and self._scenario_rng is not None:
            return self._scenario_rng
        return self._np_random  # type: ignore[attr-defined]

    def recorded_genome(self) -> Genome:
        """The realised scenario so far: a genome with one gene per draw, replaying exactly."""
        return self.genome.with_genes(self.tape.recorded())

    # -- gymnasium API --------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """The stock reset, with its scenario drawn from the genome (gymnasium's ``Env.reset``).

        Args:
            seed: with no genome, plays the empty genome of this seed (None: a fresh seed); with
                one, it only reseeds the draw of later fresh seeds.
            options: ``{"genome": genome}`` (a `Genome` or its dict) plays that scenario; its
                benchmark must be this environment's (ValueError).
        """
        self.genome = self._resolve_genome(seed, options)
        self.tape = GeneTape(self.genome.genes, self.genome.seed)
        self._np_random = noise_stream(self.genome.seed)
        self._np_random_seed = self.genome.seed
        self._scenario_rng = self._scenario_generator()
        self._drawing_scenario = True
        self._resetting = True
        try:
            obs, info = super().reset()  # type: ignore[misc]
            extra = self._draw_extra_scenario()
        finally:
            self._drawing_scenario = False
            self._resetting = False
        self._t = 0
        return obs, {**info, **extra}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """The stock step, with the failure's action transform, the step budget and, at the
        episode's end, ``outcome`` and ``failure`` in the info (gymnasium's ``Env.step``).

        Args:
            action: the policy's action.
        """
        if self._resetting:  # a settling step some stock resets take: noise stream, no clock
            self._drawing_scenario = False
            try:
                return super().step(action)  # type: ignore[misc]
            finally:
                self._drawing_scenario = True
        disturbance, self._disturbance = self._disturbance, None
        if disturbance is not None:
            self._apply_force(disturbance)
        obs, reward, terminated, _, info = super().step(  # type: ignore[misc]
            self._transform_action(action, self._t)
        )
        if disturbance is not None:
            self._clear_force()
        terminated = self._terminated(obs, terminated, info)
        self._t += 1
        truncated = not terminated and self._t >= self.max_episode_steps
        if terminated or truncated:
            outcome = self._outcome(obs, terminated, info) if terminated else self.BUDGET_OUTCOME
            info = {**info, "outcome": outcome, "failure": outcome not in self.SUCCESS_OUTCOMES}
        return obs, float(reward), bool(terminated), bool(truncated), info
