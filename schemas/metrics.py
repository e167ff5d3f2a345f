"""The one table of MLflow metric names, grouped by what they measure.

A name is ``group/metric``. MLflow's chart view makes a section per group, in alphabetical
order, and orders a section's charts alphabetically, so the groups are named to open with
what a person comparing methods looks for first:

- ``final_test/``: the final and the validation-selected policy on the final test set
  (logged once, after the last epoch);
- ``robustness/``: per epoch, the held-out test set's failure rate and reward, then the
  validation set's (``failure_rate``, ``reward``, ``validation_*``: the first row of charts);
- ``robustness_detail/``: the standard errors (per epoch and of the final test) and the test
  episodes' mean length;
- ``search/``: what the GA (or another method's search) did and what its curriculum is like
  (size, bred share, distance, lengths, fallback draws; a method's own figures as
  ``search/<key>``);
- ``timing/``: seconds per stage;
- ``training/``: what training played (episodes, failures, coverage, distance) and the steps
  so far.

`EpochRecord.metrics` and the tracking code use these constants only; docs/metrics.md is
`metrics_reference()`.
"""

from __future__ import annotations

from typing import NamedTuple


class MetricName(NamedTuple):
    name: str
    description: str


def _m(name: str, description: str) -> str:
    TABLE.append(MetricName(name, description))
    return name


TABLE: list[MetricName] = []

FINAL_FAILURE_RATE = _m("final_test/final_failure_rate", "Last epoch's policy, final test set.")
FINAL_FAILURE_RATE_STDERR = _m(
    "robustness_detail/final_failure_rate_stderr", "Its standard error (final test)."
)
FINAL_REWARD = _m("final_test/final_reward", "Last epoch's policy: mean reward.")
SELECTED_FAILURE_RATE = _m(
    "final_test/selected_failure_rate", "The validation-selected (registered) policy."
)
SELECTED_FAILURE_RATE_STDERR = _m(
    "robustness_detail/selected_failure_rate_stderr", "Its standard error (final test)."
)
SELECTED_REWARD = _m("final_test/selected_reward", "The selected policy: mean reward.")
SELECTED_EPOCH = _m("final_test/selected_epoch", "The epoch the validation set selected.")

FAILURE_RATE = _m("robustness/failure_rate", "Test-set failure rate of the epoch's policy.")
REWARD = _m("robustness/reward", "Test-set mean reward of the epoch's policy.")
VALIDATION_FAILURE_RATE = _m(
    "robustness/validation_failure_rate", "Validation-set failure rate (selects the epoch)."
)
VALIDATION_REWARD = _m("robustness/validation_reward", "Validation-set mean reward.")

FAILURE_RATE_STDERR = _m("robustness_detail/failure_rate_stderr", "Binomial s.e. of it.")
REWARD_STDERR = _m("robustness_detail/reward_stderr", "Standard error of the mean reward.")
EPISODE_LENGTH = _m("robustness_detail/episode_length", "Mean test episode length (steps).")

CURRICULUM_SIZE = _m("search/curriculum_size", "Scenarios in the epoch's curriculum.")
BRED_SHARE = _m(
    "search/bred_share", "Share of the curriculum the GA bred (not from a random population)."
)
CURRICULUM_DISTANCE = _m(
    "search/curriculum_distance", "Mean distance between consecutive curriculum scenarios."
)
CURRICULUM_LINEAGES = _m(
    "search/curriculum_lineages",
    "Founding failures the curriculum descends from (its genomes' distinct seeds).",
)
ITERATIONS = _m("search/iterations", "GA iterations (populations evaluated).")
SEARCH_EPISODES = _m("search/episodes", "Episodes the search played.")
SEARCH_ENV_STEPS = _m("search/env_steps", "Environment steps the search took.")
GENOME_LENGTH = _m("search/genome_length", "Mean genes per curriculum genome, as bred.")
REALISED_LENGTH = _m("search/realised_length", "Mean draws per realised curriculum scenario.")
FALLBACK_SHARE = _m("search/fallback_share", "Share of scenarios with a fallback draw.")
FALLBACK_DRAWS = _m("search/fallback_draws", "Mean fallback draws per scenario.")
SEARCH_PREFIX = "search/"
"""A method's own search figures are ``search/<key>`` (SPDL's KL, POET's pairs...)."""

SEARCH_SECONDS = _m("timing/search_seconds", "Seconds of the search.")
TRAIN_SECONDS = _m("timing/train_seconds", "Seconds of training.")
EVAL_SECONDS = _m(
    "timing/eval_seconds",
    "Seconds of evaluation (test, validation and curriculum-retest episodes; a split one's "
    "parts added up).",
)
EPOCH_SECONDS = _m("timing/epoch_seconds", "The three together.")
WALL_SECONDS = _m(
    "timing/wall_seconds",
    "Wall-clock seconds since the epoch before's commit: below epoch_seconds where a lone run "
    "evaluated the epoch before beside this one's search and training.",
)

TRAIN_EPISODES = _m("training/episodes", "Training episodes played.")
TRAIN_FAILURE_RATE = _m("training/failure_rate", "Share of training episodes that failed.")
COVERAGE = _m("training/coverage", "Share of the curriculum played in training.")
CURRICULUM_FAILED_AGAIN = _m(
    "training/curriculum_failed_again",
    "Of the curriculum's scenarios the frozen policy failed, the share the trained one fails.",
)
TRAIN_DISTANCE = _m(
    "training/genetic_distance", "Mean distance between consecutive training scenarios."
)
TRAIN_STEPS_TOTAL = _m("training/steps_total", "The policy's training steps since the start.")
ENV_STEPS_TOTAL = _m("training/env_steps_total", "Training + search env steps since the start.")

GATE_PREFIX = "gate/"
"""A promotion gate's figures on the challenger's run (`tasks.promotion`)."""


def metrics_reference() -> str:
    """Every metric name and what it measures, as a Markdown table."""
    lines = ["| metric | what it measures |", "|---|---|"]
    lines += [f"| `{m.name}` | {m.description} |" for m in TABLE]
    return "\n".join(lines) + "\n"
