"""Durable file replacement: a file is either its old or its new content, even across a crash
or a power loss.

Every file of a run directory is written through `replacing`: the content goes to a temporary
name next to the target, is flushed to disk (``fsync``), renamed over the target, and the
directory entry is flushed too. A killed process leaves at worst a stray ``.<name>.tmp``.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


def _fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextmanager
def replacing(path: Path) -> Iterator[Path]:
    """Yield a temporary path to write ``path``'s new content to; on success it replaces
    ``path`` durably, on an exception it is removed and ``path`` is left as it was.

    Args:
        path: the file to replace (its directory is created where missing).
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        yield tmp
        _fsync(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _fsync(path.parent)


def write_atomic(path: Path, text: str) -> None:
    """Replace ``path``'s content with ``text`` durably.

    Args:
        path: the file to replace (its directory is created where missing).
        text: its new content.
    """
    with replacing(path) as tmp:
        tmp.write_text(text)
