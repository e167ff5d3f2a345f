"""Which of the search's failures make the curriculum, and how many.

- How many: ``curriculum_size`` (M_train), or with ``ga.consumption="sized"`` as many as the
  epoch is expected to play (`sized_target`); with ``ga.selection="learnability"`` the search
  looks for ``learnability_pool`` times that many.
- Which: the first found (``ga.prefer="first"``, the paper's) or the newest iterations'
  (``"latest"``), kept in generation order; with learnability, those of highest ``p (1 - p)``
  (Sampling For Learnability, Rutherford et al. 2024).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from gc_lib.ga.search import SearchOutcome
from gc_lib.rl.rollout import EpisodeResult
from schemas import Genome
from schemas.config import GAConfig

LearnabilityScorer = Callable[[list[Genome]], list[float]]
"""Success probability of the current policy on each scenario (``ga.selection="learnability"``)."""


def sized_target(curriculum_size: int, episode_steps: int, lengths: Sequence[int]) -> int:
    """How many scenarios an epoch of ``episode_steps`` steps plays about once each.

    ``episode_steps / mean(lengths)`` (rounded up), where ``lengths`` are the frozen policy's
    episode lengths on the failures found so far; never more than ``curriculum_size``.

    Args:
        curriculum_size: the most scenarios (``ga.curriculum_size``).
        episode_steps: the steps the epoch will train.
        lengths: the frozen policy's episode lengths on the failures found so far (empty:
            ``curriculum_size``).
    """
    if not lengths:
        return curriculum_size
    return max(1, min(curriculum_size, math.ceil(episode_steps / float(np.mean(lengths)))))


def curriculum_target(
    config: GAConfig, found: Sequence[EpisodeResult], episode_steps: int | None
) -> int:
    """The curriculum's size given the failures found so far.

    Args:
        config: the run's GA settings.
        found: the failures found so far.
        episode_steps: the steps the epoch will train (``ga.consumption="sized"``; None:
            ``curriculum_size``).
    """
    if episode_steps is None:
        return config.curriculum_size
    return sized_target(config.curriculum_size, episode_steps, [r.length for r in found])


def failures_to_search(config: GAConfig, target: int, learnability: bool) -> int:
    """How many failures the search looks for to fill a curriculum of ``target``.

    Args:
        config: the run's GA settings.
        target: the curriculum's size.
        learnability: whether the curriculum is selected by learnability (then ``learnability_pool``
            times ``target``).
    """
    return math.ceil(config.learnability_pool * target) if learnability else target


def preferred(outcome: SearchOutcome, config: GAConfig, count: int) -> list[EpisodeResult]:
    """``count`` failures, the first found or the newest iterations', in generation order.

    Args:
        outcome: the search's failures.
        config: the run's GA settings (``prefer``).
        count: how many to keep.
    """
    if config.prefer == "latest":
        position = {id(r): i for i, r in enumerate(outcome.failures)}
        newest = [r for batch in reversed(outcome.per_iteration) for r in batch][:count]
        return sorted(newest, key=lambda r: position[id(r)])
    return outcome.failures[:count]


def most_learnable(
    kept: list[EpisodeResult], scorer: LearnabilityScorer, target: int
) -> tuple[list[EpisodeResult], dict[str, float]]:
    """The ``target`` failures of highest ``p (1 - p)`` (in generation order among ``kept``),
    with their mean learnability and the share the policy solved at least once.

    Args:
        kept: the candidate failures, in generation order.
        scorer: each candidate's success probability ``p`` (on its realised scenario).
        target: how many to keep.
    """
    if not kept:
        return kept, {}
    success = scorer([r.realised for r in kept])
    scores = [p * (1.0 - p) for p in success]
    chosen = sorted(sorted(range(len(kept)), key=lambda i: -scores[i])[:target])
    extra = {
        "learnability": float(np.mean([scores[i] for i in chosen])),
        "solvable_share": float(np.mean([success[i] > 0 for i in chosen])),
    }
    return [kept[i] for i in chosen], extra
