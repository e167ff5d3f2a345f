"""GIFs of failing test scenarios, logged to MLflow each epoch (``renders/epoch_NNNN/``).

Rendering needs an OpenGL / SDL backend that some machines lack, and an environment that draws
``rgb_array`` frames; it never fails an epoch. Where nothing can render, the epoch's renders are
skipped in one warning; a scenario that fails to render is reported and skipped, the others are
still logged.
"""

from __future__ import annotations

import logging
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from gc_lib.rl.policies import Policy
from gc_lib.rl.replay import RenderError, replay_genome
from schemas import Genome
from tasks import tracking


def render_failures(
    run_id: str,
    epoch: int,
    policy: Policy,
    failures: Sequence[tuple[int, Genome]],
    env_options: dict[str, Any],
    logger: logging.Logger | logging.LoggerAdapter,
) -> int:
    """Replay each ``(test index, scenario)`` to a GIF named after the index and the episode's
    outcome (``test_0012_crashed.gif``) and log those that rendered; their count."""
    with tempfile.TemporaryDirectory() as tmp:
        gifs = []
        for index, genome in failures:
            drawn = Path(tmp) / f"test_{index:04d}.gif"
            try:
                replay = replay_genome(genome, policy, render_to=drawn, env_options=env_options)
            except RenderError as error:  # this machine or environment renders nothing
                logger.warning("no renders for epoch %d: %s", epoch, error)
                break
            except Exception as error:  # a display error in one scenario: report, go on
                logger.warning("could not render test scenario %d: %s", index, error)
                continue
            gifs.append(drawn.rename(drawn.with_name(f"test_{index:04d}_{replay.outcome}.gif")))
        if gifs:
            tracking.log_renders(run_id, epoch, gifs)
        return len(gifs)
