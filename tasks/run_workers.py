"""The worker processes of a lone run: Prefect's process-pool task runner, started early and
never outliving the run.

`flows.genetic_curriculum` hands an epoch's evaluation (and parts of the final test) to
`RunWorkers` while its own process searches and trains the next epoch. Each worker is a fresh
interpreter (spawned) that claims a core of its own (`gc_lib.system.threads.single_core`); the
tasks it runs read and write the run directory exactly as they do in the main process.

Two guarantees on top of `prefect.task_runners.ProcessPoolTaskRunner`:

- **Warm at once**: the workers start, and import the pipeline, when the runner is entered, so
  the first evaluation does not wait for an interpreter to load JAX, torch and MLflow. They
  start without the caller's ``__main__`` (a script calling the flow needs no
  ``if __name__ == "__main__":`` guard), on a CPU other than the caller's
  (`gc_lib.system.worker_start`, a module light enough that the worker moves before it loads
  anything heavy).
- **Gone with the run**: a worker dies with the process that started it (Linux
  ``PR_SET_PDEATHSIG``), and a run that ends by an error, Ctrl-C or SIGTERM kills its workers
  before it records the end. An evaluation left running after its run was killed could
  otherwise commit an epoch while a ``gcurriculum resume`` of the same directory redoes it.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import types
from collections.abc import Iterator
from typing import Any

from prefect import task
from prefect.cache_policies import NO_CACHE
from prefect.task_runners import ProcessPoolTaskRunner

from gc_lib.system.worker_start import start_worker_process

PRELOAD = "tasks.finish"
"""What a worker imports while idle: every task a run hands it (JAX, torch, MLflow with them)."""


def _ready() -> int:
    return os.getpid()


@task(name="start-worker", cache_policy=NO_CACHE)
def start_worker() -> int:
    """Nothing but a worker's first task run: Prefect's engine takes seconds to set up in a
    fresh process (measured here: 7-8 s on an idle core), and this pays them while the run's
    first epoch searches and trains, not when its first evaluation is due."""
    return os.getpid()


@contextlib.contextmanager
def _main_left_out() -> Iterator[None]:
    """Processes spawned meanwhile do not run the caller's ``__main__`` module again (spawn's
    default, which reruns a script without an ``if __name__ == "__main__":`` guard, such as
    docs/own-environment.md's, and with it the run): the workers only run this package's tasks.
    """
    main = sys.modules["__main__"]
    sys.modules["__main__"] = types.ModuleType("__main__")
    try:
        yield
    finally:
        sys.modules["__main__"] = main


class RunWorkers(ProcessPoolTaskRunner):
    """``workers`` spawned processes that run the tasks submitted to them.

    Args:
        workers: how many (at least 1).
    """

    def __init__(self, workers: int) -> None:
        if workers < 1:
            raise ValueError(f"workers: at least 1, got {workers}")
        super().__init__(
            max_workers=workers,
            initializer=start_worker_process,
            initargs=(os.getpid(), PRELOAD),
        )

    def duplicate(self) -> RunWorkers:
        return type(self)(self._max_workers)

    def __enter__(self) -> RunWorkers:
        super().__enter__()
        executor = self._executor
        if executor is not None:  # start every worker now (the pool would at first use)
            with _main_left_out():
                for _ in range(self._max_workers):
                    executor.submit(_ready)
        for _ in range(self._max_workers):  # a worker's first task run sets up for seconds
            self.submit(start_worker, {})
        return self

    def worker_pids(self) -> list[int]:
        """The process ids of the workers started so far."""
        processes: dict[int, Any] = getattr(self._executor, "_processes", None) or {}
        return [process.pid for process in processes.values() if process.pid is not None]

    def kill(self) -> None:
        """SIGKILL every worker (a task it was running is lost; nothing it committed is)."""
        for pid in self.worker_pids():
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                continue

    def __exit__(self, exc_type: Any, exc_value: Any, traceback: Any) -> None:
        if exc_type is not None:
            self.kill()
        super().__exit__(exc_type, exc_value, traceback)


__all__ = ["RunWorkers"]
