"""Shared fixtures: single-threaded torch, a competent reference lander, quiet Prefect."""

from __future__ import annotations

import os
import sys

import numpy as np
import pytest
import torch

import flows  # noqa: F401  (quiet Prefect defaults before Prefect is imported)
from gc_lib.benchmarks.lunar_lander import heuristic_actions as heuristic_policy
from tests.fixtures import mlflow_store, prefect_server  # noqa: F401  (fixtures for the suite)

torch.set_num_threads(1)  # as every run; a CPU of its own comes with the first task
# One process per run, in the test's process or in the CLI processes tests start, whatever CPUs
# happen to be unclaimed when it starts: a run's second process (tests/flows/test_lone_run.py
# asks for it) would only compete with the other pytest worker for the same two cores.
os.environ.setdefault("GCURRICULUM_CORES", "1")


def _absl_handler_on_the_real_stderr() -> None:
    """absl (imported with SBX's JAX stack) builds its logging handler on the ``sys.stderr`` of
    its import: under pytest, a capture stream. Prefect's first import configures logging
    (``logging.config.dictConfig``), which closes every handler; when that import happens in
    an in-process CLI call (typer's CliRunner, which swaps ``sys.stderr``), absl's handler
    closes the stream it holds, as it is neither the current nor the real stderr: pytest's
    capture, and the rest of the session fails with "I/O operation on closed file" (seen:
    tests/gc_lib/results/test_curriculum_retest.py, then test_grid_progress.py, in one
    process). A real process never meets this (its stderr is the real one); the tests point
    absl's handler at the real stderr, which absl never closes."""
    try:
        from absl import logging as absl_logging
    except ImportError:  # no absl: no such handler
        return
    absl_logging.get_absl_handler().python_handler.stream = sys.__stderr__


_absl_handler_on_the_real_stderr()


def zero_policy(observations: np.ndarray) -> np.ndarray:
    """Engines off: the lander free-falls and crashes."""
    return np.zeros((len(observations), 2), dtype=np.float32)


@pytest.fixture
def lander_heuristic():
    return heuristic_policy


@pytest.fixture
def engines_off():
    return zero_policy


LONGEST_FIRST = (
    "tests/stack/",
    "tests/flows/test_compare_flow.py",
    "tests/flows/test_kill_resume.py",
    "tests/flows/test_deployments.py",
)
"""Where the collection begins: the stack's tests (406 s together in a fresh-clone run,
2026-12-24), then the modules of the longest single tests (179, 116 and 59, 58 s)."""


def _place(item: pytest.Item) -> int:
    found = (i for i, prefix in enumerate(LONGEST_FIRST) if item.nodeid.startswith(prefix))
    return next(found, len(LONGEST_FIRST))


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """`LONGEST_FIRST` first, in its order, the rest in theirs. pytest-xdist's worksteal hands
    each worker a contiguous share of this list and a worker that runs dry takes the tail of
    another's: tests at the front stay with the worker that began them, and the schedule ends
    on short tests, not with one worker alone in a long one. The stack fixture is
    module-scoped, so a stack module split over two workers started a stack (and its
    PostgreSQL, Prefect and MLflow servers) on each."""
    items.sort(key=_place)
