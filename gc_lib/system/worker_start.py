"""The first act of a lone run's worker process (`tasks.run_workers`): die with the run, move
off its CPU, then load the pipeline.

It lives apart from the task runner on purpose: a spawned worker imports the module of its
initializer before calling it, and this one imports nothing heavy (no Prefect, JAX or torch),
so what the worker loads afterwards takes the CPU it moved to, not the one on which the run
searches and trains.
"""

from __future__ import annotations

import contextlib
import ctypes
import importlib
import logging
import os
import signal

from gc_lib.system.threads import machine_cpus, single_core

_PR_SET_PDEATHSIG = 1


def start_worker_process(parent: int, preload: str) -> None:
    """Die with ``parent`` (Linux ``PR_SET_PDEATHSIG``; exit at once if it is already gone),
    take a CPU other than the parent's, ignore Ctrl-C, then import ``preload``.

    Args:
        parent: the run's process id.
        preload: the module the worker's tasks need, imported while the worker is idle.
    """
    with contextlib.suppress(OSError, AttributeError):  # not Linux: the run kills them itself
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent:  # the parent died before the signal was asked for
        os._exit(1)
    # off the parent's CPU (a spawned process inherits its pin) before the imports below: they
    # take seconds of CPU the parent's search and training would otherwise lose
    others = set(machine_cpus()) - set(os.sched_getaffinity(parent))
    if others:
        os.sched_setaffinity(0, others)
    single_core()
    # Ctrl-C reaches the whole process group: the run answers it (and kills its workers), a
    # worker would only print a traceback of its own
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # the run's quiet defaults (flows.quiet) came with its environment; its logging filters not
    logging.getLogger("EventsWorker").setLevel(logging.ERROR)
    importlib.import_module(preload)


__all__ = ["start_worker_process"]
