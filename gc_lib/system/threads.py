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
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path
from typing import IO

import torch

PIN_ENV = "GCURRICULUM_PIN_CPU"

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
