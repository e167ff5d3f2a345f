"""The gene tape: genes first, then the seed's stream; everything recorded; numpy-exact."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from gc_lib.genome.tape import GeneTape, TapeGenerator, noise_stream, scenario_stream


def test_genes_are_consumed_in_order_then_fallback_is_recorded() -> None:
    tape = GeneTape([0.25, 0.5], seed=7)
    assert tape.uniform(0.0, 4.0) == 1.0
    assert tape.integers(0, 10) == 5
    fallback = scenario_stream(7).random()
    assert tape.quantile() == fallback
    assert tape.recorded() == (0.25, 0.5, fallback)
    assert (tape.consumed, tape.genes_used) == (3, 2)


def test_fallback_draws_equal_numpy_generator_bit_for_bit() -> None:
    reference = np.random.Generator(np.random.PCG64(np.random.SeedSequence(123)))
    generator = TapeGenerator(GeneTape([], seed=123))
    assert np.array_equal(generator.uniform(0, 6.67, size=(12,)), reference.uniform(0, 6.67, 12))
    assert generator.uniform(-1000, 1000) == reference.uniform(-1000, 1000)


def test_integers_cover_range_and_never_reach_high() -> None:
    tape = GeneTape([0.0, 0.999999999999, np.nextafter(1.0, 0.0)], seed=0)
    assert [tape.integers(3, 7) for _ in range(3)] == [3, 6, 6]
    with pytest.raises(ValueError, match="low < high"):
        GeneTape([], seed=0).integers(2, 2)


def test_tape_generator_array_shapes_and_choice() -> None:
    generator = TapeGenerator(GeneTape([0.1] * 10, seed=0))
    assert generator.random((2, 3)).shape == (2, 3)
    ints = generator.integers(5, size=3)
    assert ints.dtype == np.int64 and list(ints) == [0, 0, 0]
    assert generator.choice(["a", "b", "c"]) == "a"


def test_unsupported_generator_method_fails_loudly() -> None:
    generator = TapeGenerator(GeneTape([], seed=0), owner="MyEnv-v0")
    with pytest.raises(
        AttributeError, match=r"MyEnv-v0 calls np_random.exponential while drawing its scenario"
    ):
        generator.exponential(1.0)


def test_array_bounds_and_sizes_match_numpy_bit_for_bit_on_the_fallback() -> None:
    """Pendulum draws ``uniform(low=-high, high=high)`` with arrays; MuJoCo ``uniform(size=n,
    low=a, high=b)``: with no genes the values equal a stock generator's of the same seed."""
    high = np.array([np.pi, 1.0])
    tape = TapeGenerator(GeneTape([], seed=7))
    stock = scenario_stream(7)
    assert np.array_equal(tape.uniform(low=-high, high=high), stock.uniform(low=-high, high=high))
    assert np.array_equal(
        tape.uniform(size=3, low=-0.01, high=0.01), stock.uniform(size=3, low=-0.01, high=0.01)
    )
    assert np.array_equal(tape.random(4), stock.random(4))


def test_normal_choice_and_integers_follow_their_distributions() -> None:
    rng = np.random.default_rng(3)
    tape = TapeGenerator(GeneTape(rng.random(4000).tolist(), seed=0))
    normals = np.asarray(tape.normal(2.0, 3.0, size=2000))
    assert stats.kstest(normals, "norm", args=(2.0, 3.0)).pvalue > 0.01
    picks = np.asarray(tape.choice(3, size=1500, p=[0.2, 0.3, 0.5]))
    counts = np.bincount(picks, minlength=3)
    assert stats.chisquare(counts, [300, 450, 750]).pvalue > 0.01
    assert set(np.asarray(tape.integers(5, size=200, endpoint=True)).tolist()) <= set(range(6))
    z = TapeGenerator(GeneTape([0.0, 0.5], seed=0)).standard_normal(2)
    assert np.isfinite(z).all() and z[1] == 0.0


def test_noise_stream_is_independent_of_scenario_stream() -> None:
    assert noise_stream(5).random() != scenario_stream(5).random()
    assert noise_stream(5).random() == noise_stream(5).random()
