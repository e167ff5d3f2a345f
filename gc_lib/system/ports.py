"""A free TCP port on this machine's loopback, for a server started here (a local tracking
server, a stack or a Dask scheduler in the perf scripts and tests)."""

from __future__ import annotations

import socket


def free_port() -> int:
    """A port on 127.0.0.1 that nothing holds now (the system's pick; another process may take
    it before the caller binds it)."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])
