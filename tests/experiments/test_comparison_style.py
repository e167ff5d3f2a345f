"""The comparison plot gives every method its own look."""

from experiments.comparison import method_style
from gc_lib.methods.registry import METHODS


def test_every_method_has_its_own_colour() -> None:
    styles = [method_style(i) for i in range(20)]
    assert len({color for color, _ in styles}) == 20
    assert len(METHODS) <= 20


def test_neighbouring_methods_differ_in_colour_and_marker() -> None:
    for i in range(19):
        (c1, m1), (c2, m2) = method_style(i), method_style(i + 1)
        assert c1 != c2 and m1 != m2
