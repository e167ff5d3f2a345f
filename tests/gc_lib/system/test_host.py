"""The machine runs record: CPU model with family and model numbers, architecture, widest
vector set and library versions, read from a cpuinfo file."""

from __future__ import annotations

import importlib.metadata
import platform
from pathlib import Path

from gc_lib.system.host import host_description

CPUINFO = """processor\t: 0
vendor_id\t: AuthenticAMD
cpu family\t: 26
model\t\t: 2
model name\t: AMD EPYC
flags\t\t: fpu sse4_2 avx avx2 avx512f avx512vl

processor\t: 1
cpu family\t: 25
model\t\t: 1
model name\t: not the first processor
flags\t\t: fpu sse4_2
"""


def _libraries() -> str:
    return ", ".join(
        f"{name} {importlib.metadata.version(name)}" for name in ("numpy", "torch", "jax", "jaxlib")
    )


def test_the_first_processor_with_family_model_and_widest_vector_set(tmp_path: Path) -> None:
    cpuinfo = tmp_path / "cpuinfo"
    cpuinfo.write_text(CPUINFO)
    assert host_description(cpuinfo) == (
        f"AMD EPYC (family 26, model 2), {platform.machine()}, avx512f; {_libraries()}"
    )
    cpuinfo.write_text(CPUINFO.replace(" avx512f avx512vl", ""))
    assert host_description(cpuinfo).startswith(
        f"AMD EPYC (family 26, model 2), {platform.machine()}, avx2; "
    )


def test_without_cpuinfo_it_names_the_platform_processor(tmp_path: Path) -> None:
    described = host_description(tmp_path / "absent")
    machine = ", ".join(p for p in (platform.processor() or "unknown CPU", platform.machine()) if p)
    assert described == f"{machine}; {_libraries()}"
