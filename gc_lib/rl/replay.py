"""Replay one scenario: play a genome with a policy, record the trajectory, optionally render.

Replays are exact: the same genome and the same actions give the same trajectory bit for bit,
and `Replay.recorded` (one gene per scenario draw) replays identically to the genome it came
from, even when that genome was shorter than the scenario needed.

A rendered replay draws only the frames its GIF shows: every ``stride``-th step (and the last,
where the episode ends), the stride chosen so that the GIF plays in the environment's own time
at no more than `GIF_FPS` frames per second (LunarLander's 50 steps a second: every 2nd step;
Hopper's and Walker's 125: every 5th). Software OpenGL draws a MuJoCo frame in tens of
milliseconds to a few tenths of a second, so drawing the frames a GIF drops was most of a
MuJoCo render's time.
"""

from __future__ import annotations

import gc
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gc_lib.benchmarks import make_env
from gc_lib.rl.policies import Policy, act
from schemas import Genome

GIF_FPS = 25
"""At most this many GIF frames per second of episode time (GIF delays are in 1/100 s)."""
DEFAULT_RENDER_FPS = 30
"""Steps per second of an environment whose metadata has no ``render_fps``."""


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
    env_options: dict[str, Any] | None = None,
) -> Replay:
    """Play ``genome`` once with ``policy`` (one observation at a time, through `act`'s
    fixed batch shape, as rollouts call it).

    ``max_episode_steps`` None: the benchmark's own budget. ``env_options``: what else the
    run's environments were made with (a gymnasium environment's failure spec).
    ``render_to``: a GIF of the episode in real time (see the module docstring); rendering
    does not change the trajectory.

    Args:
        genome: the scenario played.
        policy: the policy that plays it.
        max_episode_steps: the step budget (None: the benchmark's).
        render_to: where the GIF goes (None: no rendering; `RenderError` where this machine cannot
            draw).
        env_options: the run's other environment keyword arguments (None: none).
    """
    options = dict(env_options or {})
    if max_episode_steps is not None:
        options["max_episode_steps"] = max_episode_steps
    env = make_env(genome.benchmark, **options)
    if render_to is not None:
        # asked before making it with render_mode, which gymnasium would warn about first
        modes = list(env.metadata.get("render_modes", []))
        env.close()
        if "rgb_array" not in modes:
            raise RenderError(
                f"{genome.benchmark} draws no frames (its render_modes: {modes}), "
                "so there is no GIF to make"
            )
        env = make_env(genome.benchmark, render_mode="rgb_array", **options)
    obs, info = env.reset(options={"genome": genome})
    scenario = {k: v for k, v in info.items() if isinstance(v, int | float | str)}
    observations, actions, rewards = [obs], [], []
    steps_per_second = float(env.metadata.get("render_fps") or DEFAULT_RENDER_FPS)
    stride = gif_stride(steps_per_second)
    frames = [_first_frame(env, genome.benchmark)] if render_to is not None else []
    while True:
        action = act(policy, obs[None, :])[0]
        obs, reward, terminated, truncated, info = env.step(action)
        observations.append(obs)
        actions.append(action)
        rewards.append(reward)
        ended = terminated or truncated
        if render_to is not None and (len(rewards) % stride == 0 or ended):
            frames.append(env.render())
        if ended:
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
        write_gif(frames, render_to, frame_ms=1000 * stride / steps_per_second)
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


def gif_stride(steps_per_second: float, gif_fps: int = GIF_FPS) -> int:
    """Render every this-many steps: the smallest stride showing at most ``gif_fps`` frames
    per second of episode time (50 steps/s → 2, 125 → 5, 25 or fewer → 1).

    Args:
        steps_per_second: the environment's steps per second of episode time.
        gif_fps: the most GIF frames per second.
    """
    return max(1, math.ceil(steps_per_second / gif_fps - 1e-9))


def write_gif(frames: list[np.ndarray], path: Path, frame_ms: float, downscale: int = 2) -> Path:
    """Write ``frames``, ``downscale`` times smaller, as a looping GIF showing each frame for
    ``frame_ms`` milliseconds.

    Args:
        frames: the frames, RGB arrays of one shape.
        path: the GIF file (its directory is made where missing).
        frame_ms: how long each frame shows, in milliseconds.
        downscale: the factor each side is shrunk by (every ``downscale``-th pixel kept).
    """
    import imageio.v3 as iio  # here: only a render needs it

    path.parent.mkdir(parents=True, exist_ok=True)
    clip = np.stack(frames)[:, ::downscale, ::downscale]
    iio.imwrite(path, clip, duration=frame_ms, loop=0)
    return path
