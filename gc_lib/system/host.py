"""The machine a run is computed on, as run manifests record it. On one CPU model with one set
of library versions a run repeats to the last digit; on another the same config and seed can
be another training from the first epoch on (seen here: the 40-epoch grid's base seed 2 tested
89.8 % after its first epoch on the machine that trained it, 40.6 % on an Intel Xeon and on an
AMD EPYC with AVX-512). A record that names its machine tells whoever restarts it whether the
restart can repeat it."""

from __future__ import annotations

import importlib.metadata
import os
import platform
from pathlib import Path

CPUINFO = Path("/proc/cpuinfo")
VECTOR_SETS = ("avx512f", "avx2", "avx", "sse4_2")
"""x86 vector instruction sets, widest first: the widest one the CPU has is the one compiled
kernels (XLA's, torch's) choose by, and so part of what decides a run's digits."""
LIBRARIES = ("numpy", "torch", "jax", "jaxlib")


def host_description(cpuinfo: Path = CPUINFO) -> str:
    """``<CPU model> (family F, model M), <architecture>[, <widest vector set>]; <library>
    <version>, ...``: the CPU as the kernel names it, with its family and model numbers where
    it gives them (a name such as "AMD EPYC" covers several generations), or
    ``platform.processor()`` where there is no ``/proc/cpuinfo``; then the installed versions
    of the numerical libraries a training runs on.

    Args:
        cpuinfo: the kernel's CPU description to read (default ``/proc/cpuinfo``; unreadable:
            ``platform.processor()`` names the CPU).
    """
    model, flags = _cpu(cpuinfo)
    machine = [model or platform.processor() or "unknown CPU", platform.machine()]
    widest = next((name for name in VECTOR_SETS if name in flags), None)
    if widest is not None:
        machine.append(widest)
    return ", ".join(part for part in machine if part) + "; " + ", ".join(_libraries())


def _cpu(cpuinfo: Path) -> tuple[str, set[str]]:
    """The first processor's model (name, family and model numbers) and flags in ``cpuinfo``
    (empty where unreadable)."""
    try:
        text = cpuinfo.read_text()
    except OSError:
        return "", set()
    fields: dict[str, str] = {}
    for line in text.splitlines():
        if not line.strip():
            if fields:
                break
            continue
        key, _, value = line.partition(":")
        fields.setdefault(key.strip(), value.strip())
    model = fields.get("model name", "")
    if model and "cpu family" in fields and "model" in fields:
        model += f" (family {fields['cpu family']}, model {fields['model']})"
    return model, set(fields.get("flags", "").split())


def _libraries() -> list[str]:
    found = []
    for name in LIBRARIES:
        try:
            found.append(f"{name} {importlib.metadata.version(name)}")
        except importlib.metadata.PackageNotFoundError:
            continue
    return found


def memory_bytes() -> int:
    """The machine's physical memory (what a replay buffer may take at most)."""
    return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
