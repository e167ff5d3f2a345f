"""One core per training process: the one place where thread and CPU settings are made.

A run is single-threaded by design (two runs use two cores better than one run uses two). Torch
obeys ``torch.set_num_threads(1)``. XLA, which computes SBX's updates, has no thread-count
setting on the CPU (``XLA_FLAGS`` such as ``--xla_cpu_multi_thread_eigen=false`` do not make it
single-threaded), but it runs on the CPUs its threads may use. So `single_core` pins every
thread of the process to one CPU; threads and processes started later inherit it. Measured on
this project's 2-core machines (SAC, [64, 64], 8 fused updates every 8 steps;
`perf/training_throughput.py`, record docs/results/training-throughput/2026-12-16-b.md):
pinned 943 training steps/s, not pinned 769.

A process claims its CPU by holding an exclusive ``flock`` on a per-CPU lock file for the rest of
its life (released by the kernel however the process ends), so two runs on one machine (two
``gcurriculum train``, or ``compare``'s Dask workers) take different CPUs. When every CPU is
claimed, the process is not pinned. ``GCURRICULUM_PIN_CPU=0`` turns pinning off (torch stays
single-threaded).

The same claims tell a lone run from one that shares the machine: `run_processes` gives a run
as many processes (each on one core) as it may use, two when it finds another CPU unclaimed
(`flows.genetic_curriculum` then evaluates an epoch in a second process while the next one
searches and trains), one when a grid's workers or another run hold the others.
``GCURRICULUM_CORES`` (or the flow's ``cores``) says how many instead.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path
from typing import IO

PIN_ENV = "GCURRICULUM_PIN_CPU"
CORES_ENV = "GCURRICULUM_CORES"
AUTO_PROCESSES = 2
"""The most processes a lone run takes by itself: its main one, and one that evaluates an epoch
while the next one trains (more only speed up the final test; ask for them with ``cores``)."""

_claim: tuple[int, IO[bytes]] | None = None


def _lock_dir() -> Path:
    directory = Path(tempfile.gettempdir()) / f"gcurriculum-cpus-{os.getuid()}"
    directory.mkdir(mode=0o700, exist_ok=True)
    return directory


def machine_cpus() -> list[int]:
    """The CPUs this process may be given: the cgroup's, else every online one (not the
    affinity it inherited, which a pinned parent narrowed to the parent's CPU)."""
    try:
        text = Path("/sys/fs/cgroup/cpuset.cpus.effective").read_text().strip()
    except OSError:
        text = ""
    cpus: list[int] = []
    for part in filter(None, text.split(",")):
        low, _, high = part.partition("-")
        cpus.extend(range(int(low), int(high or low) + 1))
    return cpus or list(range(os.cpu_count() or 1))


def _pin_threads(cpus: set[int]) -> None:
    for tid in os.listdir("/proc/self/task"):
        try:
            os.sched_setaffinity(int(tid), cpus)
        except OSError:  # a thread that just ended, or a CPU out of reach
            continue


def _claim_cpu(cpus: list[int]) -> tuple[int, IO[bytes]] | None:
    directory = _lock_dir()
    for cpu in cpus:
        handle = (directory / f"{cpu}.lock").open("ab")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            os.sched_setaffinity(0, {cpu})  # fails for a CPU outside this process's reach
        except OSError:
            handle.close()
            continue
        return cpu, handle
    return None


def single_core() -> int | None:
    """Single-threaded torch, and the process pinned to a CPU of its own (claimed once, then
    re-applied, so threads started since are pinned too). Returns the CPU, None if unpinned."""
    global _claim
    import torch  # here: a worker process claims its CPU before it loads anything heavy

    torch.set_num_threads(1)
    if os.environ.get(PIN_ENV, "1") == "0" or not hasattr(os, "sched_setaffinity"):
        return None
    cpus = machine_cpus()
    if _claim is None and len(cpus) > 1:
        _claim = _claim_cpu(cpus)
    if _claim is None:  # one CPU, or all claimed: no pin, nor the one a parent left us
        _pin_threads(set(cpus))
        return None
    _pin_threads({_claim[0]})
    return _claim[0]


def claimed_cpu() -> int | None:
    """The CPU this process claimed (None: none yet, or pinning off)."""
    return _claim[0] if _claim is not None else None


def free_cpus() -> list[int]:
    """The machine's CPUs no other process has claimed (this process's own claim included)."""
    if os.environ.get(PIN_ENV, "1") == "0" or not hasattr(os, "sched_setaffinity"):
        return []
    directory = _lock_dir()
    free = []
    for cpu in machine_cpus():
        if _claim is not None and cpu == _claim[0]:
            free.append(cpu)
            continue
        with (directory / f"{cpu}.lock").open("ab") as handle:
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                continue
            fcntl.flock(handle, fcntl.LOCK_UN)
            free.append(cpu)
    return free


def requested_processes() -> int | None:
    """``GCURRICULUM_CORES`` as a number of processes (None: unset; ValueError, naming the
    variable, unless a whole number of at least 1)."""
    text = os.environ.get(CORES_ENV, "").strip()
    if not text:
        return None
    if not text.isdigit() or int(text) < 1:
        raise ValueError(f"{CORES_ENV}: a whole number of processes (1 or more), got {text!r}")
    return int(text)


def run_processes(cores: int | None = None) -> int:
    """How many processes a training run uses, one core each.

    Args:
        cores: that many (at least 1: ValueError); None: ``GCURRICULUM_CORES`` when set, else
            up to `AUTO_PROCESSES` when that many CPUs are unclaimed (`free_cpus`; this process
            claims its own first), else 1. With pinning off nothing tells the run it is alone:
            1.
    """
    if cores is None:
        cores = requested_processes()
    if cores is not None:
        if cores < 1:
            raise ValueError(f"cores: at least 1 process, got {cores}")
        return cores
    single_core()
    return max(1, min(AUTO_PROCESSES, len(free_cpus())))
