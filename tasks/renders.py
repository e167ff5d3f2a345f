"""GIFs of failing test scenarios, logged to MLflow each epoch (``renders/epoch_NNNN/``).

Rendering needs an OpenGL / SDL backend that some machines lack; it never fails an epoch. A
scenario that cannot be rendered is reported and skipped; the others are still logged.
"""

from __future__ import annotations

import logging
import tempfile
from collections.abc import Sequence
from pathlib import Path

from gc_lib.policies import Policy
from gc_lib.replay import replay_genome
from gc_lib.rollout import EpisodeResult
from tasks import tracking


def render_failures(
    run_id: str,
    epoch: int,
    policy: Policy,
    failures: Sequence[tuple[int, EpisodeResult]],
    max_episode_steps: int,
    logger: logging.Logger | logging.LoggerAdapter,
) -> int:
    """Replay each ``(test index, result)`` to a GIF and log those that rendered; their count."""
    with tempfile.TemporaryDirectory() as tmp:
        gifs = []
        for index, result in failures:
            gif = Path(tmp) / f"test_{index:04d}_{result.outcome}.gif"
            try:
                replay_genome(
                    result.genome, policy, max_episode_steps=max_episode_steps, render_to=gif
                )
            except Exception as error:  # no OpenGL/SDL, a display error...: report, go on
                logger.warning("could not render test scenario %d: %s", index, error)
                continue
            gifs.append(gif)
        if gifs:
            tracking.log_renders(run_id, epoch, gifs)
        return len(gifs)
