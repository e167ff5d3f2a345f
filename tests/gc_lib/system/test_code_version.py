"""The code version runs record: a commit, marked dirty by changes to tracked files only."""

from __future__ import annotations

import subprocess
from pathlib import Path

from gc_lib.system.code_version import code_version


def _git(root: Path, *args: str) -> str:
    return subprocess.run(
        ["git", "-C", str(root), "-c", "user.name=t", "-c", "user.email=t@t", *args],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()


def test_a_checkout_gives_its_commit_and_dirty_only_for_tracked_changes(tmp_path: Path) -> None:
    _git(tmp_path, "init", "-q")
    (tmp_path / "a.py").write_text("x = 1\n")
    _git(tmp_path, "add", "a.py")
    _git(tmp_path, "commit", "-q", "-m", "one")
    commit = _git(tmp_path, "rev-parse", "HEAD")
    assert len(commit) == 40
    assert code_version(tmp_path) == commit
    (tmp_path / "runs.log").write_text("untracked output\n")
    assert code_version(tmp_path) == commit
    (tmp_path / "a.py").write_text("x = 2\n")
    assert code_version(tmp_path) == commit + "+dirty"


def test_outside_a_checkout_it_is_the_package_version(tmp_path: Path) -> None:
    assert code_version(tmp_path) == "package genetic-curriculum 0.1.0"
