"""Every test here runs against the real local Prefect server (`tests.fixtures`)."""

from __future__ import annotations

import pytest


@pytest.fixture(autouse=True)
def _on_a_prefect_server(prefect_server: None) -> None:
    """The session's Prefect server, started by the first test that needs it."""
