"""A free loopback port is one this process can then listen on."""

from __future__ import annotations

import socket

from gc_lib.system.ports import free_port


def test_a_free_port_can_be_listened_on_and_is_not_while_held() -> None:
    port = free_port()
    assert 1024 <= port <= 65535
    with socket.socket() as server:
        server.bind(("127.0.0.1", port))
        server.listen()
        assert free_port() != port  # the system does not hand out a held port
        with socket.create_connection(("127.0.0.1", port), timeout=5):
            pass
