"""A Dask worker plugin that keeps what every task it runs was given (its pickled run spec:
function and arguments), so that a test can look for a secret in it. Imported on the workers
of tests/stack/test_stack.py's cluster (they get the repository on PYTHONPATH)."""

from __future__ import annotations

from typing import Any

import cloudpickle
from distributed import Worker, WorkerPlugin

NAME = "task-arguments"


class TaskArguments(WorkerPlugin):
    """Records each task's run spec as it starts executing."""

    name = NAME

    def setup(self, worker: Worker) -> None:
        self.worker = worker
        self.given: list[bytes] = []

    def transition(self, key: Any, start: str, finish: str, **kwargs: Any) -> None:
        if finish != "executing":
            return
        state = self.worker.state.tasks.get(key)
        if state is not None and state.run_spec is not None:
            self.given.append(cloudpickle.dumps(state.run_spec))


def given(dask_worker: Worker) -> list[bytes]:
    """What the worker's tasks were given (for ``Client.run``)."""
    plugin = dask_worker.plugins[NAME]
    assert isinstance(plugin, TaskArguments)
    return plugin.given
