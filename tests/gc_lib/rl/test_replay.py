"""Rendered replays: the GIF holds the frames it shows, in the episode's own time, and
rendering leaves the trajectory as it is."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import tests.envs.gusty  # noqa: F401  (registers Gusty-v0)
from gc_lib.rl.replay import RenderError, gif_stride, replay_genome
from gc_lib.rl.scenarios import ScenarioSampler


def _gif(path: Path) -> tuple[int, list[int], tuple[int, int]]:
    """(frames, each frame's duration in ms, (width, height)) of a GIF."""
    with Image.open(path) as image:
        durations = []
        for index in range(image.n_frames):
            image.seek(index)
            durations.append(int(image.info["duration"]))
        return image.n_frames, durations, image.size


@pytest.mark.parametrize(
    ("steps_per_second", "stride"), [(50, 2), (125, 5), (25, 1), (30, 2), (10, 1), (75, 3)]
)
def test_the_stride_shows_at_most_25_frames_per_second(steps_per_second, stride) -> None:
    assert gif_stride(steps_per_second) == stride


def _frames(length: int, stride: int) -> int:
    """The reset frame, every ``stride``-th step's, and the last step's."""
    return 1 + length // stride + (1 if length % stride else 0)


def test_a_lander_gif_shows_every_second_step_in_real_time(tmp_path: Path, lander_heuristic):
    genome = ScenarioSampler("lunar-lander").random(np.random.default_rng(3))
    plain = replay_genome(genome, lander_heuristic)
    rendered = replay_genome(genome, lander_heuristic, render_to=tmp_path / "lander.gif")
    np.testing.assert_array_equal(rendered.observations, plain.observations)
    assert (rendered.outcome, rendered.reward) == (plain.outcome, plain.reward)
    frames, durations, size = _gif(tmp_path / "lander.gif")
    # 2 steps of 1/50 s a frame; the GIF writer merges repeated frames (a lander at rest)
    assert sum(durations) == 40 * _frames(plain.length, 2)
    assert frames <= _frames(plain.length, 2) and {d % 40 for d in durations} == {0}
    assert size == (300, 200)  # 600 × 400, halved


def test_a_hopper_gif_draws_every_fifth_step(tmp_path: Path) -> None:
    genome = ScenarioSampler("hopper").random(np.random.default_rng(0))
    gif = tmp_path / "hopper.gif"
    lunge = lambda obs: np.ones((len(obs), 3), dtype=np.float32)  # noqa: E731  (never still)
    replay = replay_genome(genome, lunge, max_episode_steps=23, render_to=gif)
    assert replay.length == 23
    frames, durations, size = _gif(gif)
    assert frames == _frames(23, 5) == 6  # steps 0, 5, 10, 15, 20 and the last, 23
    assert set(durations) == {40}  # 5 steps of 8 ms
    assert size == (240, 240)


def test_an_environment_without_frames_is_refused_in_one_line_without_a_warning(
    tmp_path: Path,
) -> None:
    genome = ScenarioSampler("tests.envs.gusty:Gusty-v0").random(np.random.default_rng(0))
    still = lambda obs: np.zeros((len(obs), 1), dtype=np.float32)  # noqa: E731
    gif = tmp_path / "gusty.gif"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # gymnasium's render-mode warning would raise here
        with pytest.raises(RenderError, match=r"^tests.envs.gusty:Gusty-v0 draws no frames "):
            replay_genome(genome, still, render_to=gif)
    assert not gif.exists()
    assert replay_genome(genome, still).length > 0  # it plays; it only does not draw
