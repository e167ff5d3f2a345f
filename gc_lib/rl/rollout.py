"""Batched rollouts: play a list of genomes with a frozen policy, many environments at once.

`RolloutPool` keeps ``n_envs`` environments of one benchmark. Each step it stacks the
observations of the environments still running, calls the policy ONCE on that batch, and steps
each environment with its action; an environment whose episode ends starts the next genome of
the queue. The GA population and the test set are both evaluated through this one loop.

The policy sees the batch through `gc_lib.rl.policies.act`, in blocks of one fixed shape: an
observation's action does not depend on how many environments are still running, so a genome
plays the same here as in `gc_lib.rl.replay.replay_genome` (and one jitted shape is one
compilation: unpadded, the tail of every rollout, where episodes end one by one, asked for up
to ``n_envs`` shapes; measured then: 11.4 s of compilation in a 15.7 s evaluation of 200
scenarios).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from gc_lib.benchmarks import make_env
from gc_lib.rl.policies import Policy, act
from schemas import Genome


@dataclass(frozen=True, slots=True)
class EpisodeResult:
    """How one genome's episode went under the policy."""

    genome: Genome
    failed: bool
    outcome: str
    reward: float
    length: int
    genes_used: int
    """How many of the genome's genes the scenario consumed (the rest came from its seed)."""
    realised: Genome
    """The scenario the episode actually drew: one gene per draw, fallback draws included,
    unused genes dropped (replays exactly like ``genome``)."""

    @property
    def fallback_draws(self) -> int:
        """Scenario draws that came from the seed's stream, not from the genome's genes."""
        return len(self.realised.genes) - self.genes_used


ProgressFn = Callable[[int, int], None]
"""Called as ``progress(done, total)`` each time an episode ends."""


def _ended(
    env: Any, genome: Genome, info: dict[str, Any], reward: float, length: int
) -> EpisodeResult:
    """How the episode ``env`` just ended went (``info``: its last step's)."""
    return EpisodeResult(
        genome=genome,
        failed=bool(info["failure"]),
        outcome=str(info["outcome"]),
        reward=reward,
        length=length,
        genes_used=env.tape.genes_used,
        realised=env.recorded_genome(),
    )


class RolloutPool:
    """A fixed set of environments of one benchmark, reused across many rollouts.

    Use it as a context manager (``with RolloutPool(...) as pool:``) so that its environments
    are closed even when a rollout raises.

    Args:
        benchmark: the benchmark (a built-in one or a gymnasium id).
        n_envs: how many environments (ValueError below 1).
        **env_kwargs: what every environment is made with (`gc_lib.benchmarks.options.env_kwargs`).
    """

    def __init__(self, benchmark: str, n_envs: int, **env_kwargs: Any) -> None:
        if n_envs < 1:
            raise ValueError(f"n_envs must be >= 1, got {n_envs}")
        self.benchmark = benchmark
        self.envs = [make_env(benchmark, **env_kwargs) for _ in range(n_envs)]
        space = self.envs[0].observation_space
        self._obs_shape = space.shape
        self._obs_dtype = space.dtype
        self.env_steps = 0
        """Total environment steps taken by this pool (all rollouts)."""
        self.episodes = 0
        """Total episodes played by this pool."""

    closed: bool = False

    def close(self) -> None:
        """Close every environment (idempotent)."""
        if not self.closed:
            for env in self.envs:
                env.close()
            self.closed = True

    def __enter__(self) -> RolloutPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def run(
        self,
        genomes: Sequence[Genome],
        policy: Policy,
        progress: ProgressFn | None = None,
    ) -> list[EpisodeResult]:
        """One episode per genome; results in the order of ``genomes``.

        Args:
            genomes: the scenarios, one episode each.
            policy: the frozen policy that plays them.
            progress: called as ``progress(done, total)`` each time an episode ends
                (None: not called).
        """
        n = len(self.envs)
        total = len(genomes)
        results: list[EpisodeResult | None] = [None] * total
        obs_buf = np.zeros((n, *self._obs_shape), dtype=self._obs_dtype)
        job = [-1] * n
        returns = [0.0] * n
        lengths = [0] * n
        next_job = 0
        done = 0

        def start(slot: int) -> bool:
            nonlocal next_job
            if next_job >= total:
                job[slot] = -1
                return False
            job[slot] = next_job
            obs, _ = self.envs[slot].reset(options={"genome": genomes[next_job]})
            next_job += 1
            obs_buf[slot] = obs
            returns[slot] = 0.0
            lengths[slot] = 0
            return True

        active = [slot for slot in range(n) if start(slot)]
        while active:
            actions = act(policy, obs_buf[active])
            still: list[int] = []
            for action, slot in zip(actions, active, strict=True):
                env = self.envs[slot]
                obs, reward, terminated, truncated, info = env.step(action)
                returns[slot] += reward
                lengths[slot] += 1
                if terminated or truncated:
                    index = job[slot]
                    results[index] = _ended(env, genomes[index], info, returns[slot], lengths[slot])
                    self.env_steps += lengths[slot]
                    self.episodes += 1
                    done += 1
                    if progress is not None:
                        progress(done, total)
                    if start(slot):
                        still.append(slot)
                else:
                    obs_buf[slot] = obs
                    still.append(slot)
            active = still
        return results  # type: ignore[return-value]
