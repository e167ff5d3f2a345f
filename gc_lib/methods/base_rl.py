"""``base``: the base RL algorithm (SAC / TD3) on random scenarios of the benchmark, with no
curriculum: everything `gc_lib.methods.method.Method` does by default."""

from __future__ import annotations

from gc_lib.methods.method import Method


class BaseRL(Method):
    """The base algorithm on fresh random scenarios every episode."""
