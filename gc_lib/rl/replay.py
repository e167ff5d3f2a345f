"""Replay one scenario: play a genome with a policy, record the trajectory, optionally render.

Replays are exact: the same genome and the same actions give the same trajectory bit for bit,
and `Replay.recorded` (one gene per scenario draw) replays identically to the genome it came
from, even when that genome was shorter than the scenario needed.
"""

from __future__ import annotations

import gc
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gc_lib.benchmarks import make_env
from gc_lib.rl.policies import Policy
from schemas import Genome


class RenderError(RuntimeError):
    """The environment cannot render on this machine (no OpenGL / SDL backend)."""


@dataclass
class Replay:
    """The full record of one episode."""

    genome: Genome
    recorded: Genome
    observations: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    outcome: str
    failed: bool
    genes_used: int
    scenario: dict[str, Any] = field(default_factory=dict)

    @property
    def reward(self) -> float:
        """Episode return, summed step by step in order (as the rollout pool sums it)."""
        total = 0.0
        for reward in self.rewards.tolist():
            total += reward
        return total

    @property
    def length(self) -> int:
        return len(self.rewards)


def replay_genome(
    genome: Genome,
    policy: Policy,
    *,
    max_episode_steps: int | None = None,
    render_to: Path | None = None,
    fps: int = 30,
    env_options: dict[str, Any] | None = None,
) -> Replay:
    """Play ``genome`` once with ``policy`` (one observation at a time).

    ``max_episode_steps`` None: the benchmark's own budget. ``env_options``: what else the
    run's environments were made with (a gymnasium environment's failure spec).
    """
    options = dict(env_options or {})
    if max_episode_steps is not None:
        options["max_episode_steps"] = max_episode_steps
    env = make_env(
        genome.benchmark, render_mode="rgb_array" if render_to is not None else None, **options
    )
    if render_to is not None and "rgb_array" not in env.metadata.get("render_modes", []):
        env.close()
        raise RenderError(
            f"{genome.benchmark} draws no frames (its render_modes: "
            f"{list(env.metadata.get('render_modes', []))}), so there is no GIF to make"
        )
    obs, info = env.reset(options={"genome": genome})
    scenario = {k: v for k, v in info.items() if isinstance(v, int | float | str)}
    observations, actions, rewards = [obs], [], []
    frames = [_first_frame(env, genome.benchmark)] if render_to is not None else []
    while True:
        action = np.asarray(policy(obs[None, :]))[0]
        obs, reward, terminated, truncated, info = env.step(action)
        observations.append(obs)
        actions.append(action)
        rewards.append(reward)
        if render_to is not None:
            frames.append(env.render())
        if terminated or truncated:
            break
    replay = Replay(
        genome=genome,
        recorded=env.recorded_genome(),
        observations=np.asarray(observations),
        actions=np.asarray(actions),
        rewards=np.asarray(rewards, dtype=np.float64),
        outcome=str(info["outcome"]),
        failed=bool(info["failure"]),
        genes_used=env.tape.genes_used,
        scenario=scenario,
    )
    env.close()
    if render_to is not None:
        write_gif(frames, render_to, fps=fps)
    return replay


def _first_frame(env: Any, benchmark: str) -> np.ndarray:
    """The reset frame; `RenderError` (the environment closed) if this machine cannot draw."""
    failure = None
    hook = sys.unraisablehook
    try:
        return env.render()
    except Exception as error:  # pygame / MuJoCo GL backends raise many types
        failure = _render_failure(benchmark, error)
        # gymnasium's half-built viewer fails again in __del__ once this error is freed
        # (leaving this block): keep that off stderr.
        sys.unraisablehook = lambda _: None
    try:
        gc.collect()
        env.close()
    finally:
        sys.unraisablehook = hook
    raise RenderError(failure)


def _render_failure(benchmark: str, error: Exception) -> str:
    text = str(error).strip()
    first = text.splitlines()[0] if text else ""
    return (
        f"cannot render {benchmark} here ({type(error).__name__}: {first}); for MuJoCo set "
        "MUJOCO_GL=egl or osmesa (an OpenGL backend this machine has), or leave out --render"
    )


def write_gif(
    frames: list[np.ndarray], path: Path, fps: int = 30, every: int = 2, downscale: int = 2
) -> Path:
    """Write every ``every``-th frame, ``downscale`` times smaller, as an animated GIF."""
    import imageio.v3 as iio

    path.parent.mkdir(parents=True, exist_ok=True)
    clip = np.stack(frames[::every])[:, ::downscale, ::downscale]
    iio.imwrite(path, clip, duration=1000 * every / fps, loop=0)
    return path
