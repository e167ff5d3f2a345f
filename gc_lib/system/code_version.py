"""The version of this project's code that is running: what run manifests and registered model
versions record, so a result can be traced to the commit that produced it."""

from __future__ import annotations

import importlib.metadata
import subprocess
from pathlib import Path

PACKAGE = "genetic-curriculum"
ROOT = Path(__file__).resolve().parents[2]
"""The source tree: a git checkout when the code runs from one (editable install or clone)."""


def code_version(root: Path = ROOT) -> str:
    """The git commit of ``root`` (``+dirty`` when tracked files have uncommitted changes), or
    ``package genetic-curriculum <version>`` where the code is not a git checkout.

    Args:
        root: the source tree (default: this project's, `ROOT`).
    """
    try:
        commit = _git(root, "rev-parse", "HEAD")
        dirty = _git(root, "status", "--porcelain", "--untracked-files=no")
    except (OSError, subprocess.SubprocessError):
        return f"package {PACKAGE} {importlib.metadata.version(PACKAGE)}"
    return commit + ("+dirty" if dirty else "")


def _git(root: Path, *args: str) -> str:
    return subprocess.run(
        ["git", "-C", str(root), *args], capture_output=True, text=True, check=True, timeout=10
    ).stdout.strip()
