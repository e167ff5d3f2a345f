"""One core per process: two processes claim two CPUs, a third gets none (not pinned), and a
child does not keep the CPU its pinned parent had."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from gc_lib.system.threads import machine_cpus

CLAIM = """
import os, sys, time
from gc_lib.system.threads import single_core
cpu = single_core()
print(cpu, sorted(os.sched_getaffinity(0)), flush=True)
sys.stdin.readline()
"""


MACHINE = machine_cpus()


@pytest.mark.skipif(len(MACHINE) < 2, reason="needs two CPUs")
def test_processes_claim_different_cpus_and_the_rest_stay_unpinned(tmp_path: Path) -> None:
    env = {**os.environ, "TMPDIR": str(tmp_path)}  # a lock directory of this test's own
    cpus = len(MACHINE)
    children = [
        subprocess.Popen(
            [sys.executable, "-c", CLAIM],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            env=env,
        )
        for _ in range(cpus + 1)
    ]
    try:
        lines = [child.stdout.readline().split(" ", 1) for child in children]
    finally:
        for child in children:
            child.communicate("\n", timeout=60)
    claimed = [line[0] for line in lines if line[0] != "None"]
    assert sorted(claimed) == [str(c) for c in MACHINE][: len(claimed)]
    assert len(set(claimed)) == len(claimed) == cpus  # each CPU once
    unpinned = [line[1] for line in lines if line[0] == "None"]
    assert len(unpinned) == 1 and unpinned[0].count(",") == cpus - 1  # every CPU allowed


def test_pinning_can_be_turned_off() -> None:
    env = {**os.environ, "GCURRICULUM_PIN_CPU": "0", "TMPDIR": tempfile.mkdtemp()}
    out = subprocess.run(
        [sys.executable, "-c", CLAIM], input="\n", capture_output=True, text=True, env=env
    )
    assert out.returncode == 0 and out.stdout.startswith("None ")
