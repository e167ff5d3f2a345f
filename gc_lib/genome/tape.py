"""The gene tape: the only source of scenario randomness a benchmark environment may use.

A draw takes the next gene (a uniform quantile in [0, 1)) and maps it into the draw's own range.
When the genes run out, the tape falls back to a generator seeded by the genome's seed and draws
the quantile from it instead. Every quantile actually used is recorded, so the realised scenario
can be written out as a genome whose genes cover every draw, and replayed exactly.

`TapeGenerator` puts a tape behind the subset of ``numpy.random.Generator`` that gymnasium's
environments call (``uniform``, ``integers``, ``random``, ``choice``, ``normal``,
``standard_normal``), so stock environment code draws its scenario from the genome unchanged: a
random genome then gives a scenario from exactly the stock distribution (same draws, same
ranges, same order).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from scipy.special import ndtri


def scenario_stream(seed: int) -> np.random.Generator:
    """Fallback stream for scenario draws past the genes.

    It is exactly gymnasium's ``np_random`` for ``seed`` (PCG64 on ``SeedSequence(seed)``), so an
    empty genome with seed ``s`` realises the same scenario as the stock environment reset with
    ``seed=s``.

    Args:
        seed: the genome's seed.
    """
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed)))


def noise_stream(seed: int) -> np.random.Generator:
    """Per-step noise stream (engine dispersion, ...), independent of the scenario stream.

    Keeping it separate makes a genome recorded from an episode that ran past its genes replay
    bit for bit: the noise does not depend on how many scenario draws came from the fallback.

    Args:
        seed: the genome's seed.
    """
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(1,))))


class GeneTape:
    """Serves genes in order, then fallback quantiles; records every quantile used.

    Args:
        genes: the genome's genes (quantiles in [0, 1)), served first, in order.
        seed: the genome's seed: the fallback stream (`scenario_stream`) once the genes run out.
    """

    __slots__ = ("_fallback", "_genes", "_position", "_recorded")

    def __init__(self, genes: Sequence[float], seed: int) -> None:
        self._genes = tuple(genes)
        self._fallback = scenario_stream(seed)
        self._position = 0
        self._recorded: list[float] = []

    @property
    def consumed(self) -> int:
        """Number of draws made so far (from genes or fallback)."""
        return self._position

    @property
    def genes_used(self) -> int:
        """Number of the genome's own genes consumed (the rest came from the fallback)."""
        return min(self._position, len(self._genes))

    def recorded(self) -> tuple[float, ...]:
        """Every quantile used so far, in draw order: the genes of the realised scenario."""
        return tuple(self._recorded)

    def quantile(self) -> float:
        """Next raw quantile in [0, 1)."""
        if self._position < len(self._genes):
            q = self._genes[self._position]
        else:
            q = float(self._fallback.random())
        self._position += 1
        self._recorded.append(q)
        return q

    def uniform(self, low: float = 0.0, high: float = 1.0) -> float:
        """``low + (high - low) * q``: numpy's formula, so fallback draws match it bit for bit.

        Args:
            low: the lower end of the range.
            high: the upper end (exclusive).
        """
        return low + (high - low) * self.quantile()

    def integers(self, low: int, high: int) -> int:
        """An integer in ``[low, high)``: ``low + floor(q * (high - low))``.

        Args:
            low: the lowest integer.
            high: one past the highest (ValueError unless above ``low``).
        """
        if high <= low:
            raise ValueError(f"integers needs low < high, got [{low}, {high})")
        span = high - low
        return low + min(math.floor(self.quantile() * span), span - 1)

    def choice(self, options: Sequence[object]) -> object:
        """One of ``options``, each with equal probability.

        Args:
            options: the values to choose from (not empty).
        """
        return options[self.integers(0, len(options))]


class TapeGenerator:
    """A stand-in for ``numpy.random.Generator`` that draws everything from a `GeneTape`.

    It provides the methods stock gymnasium environments call to draw a scenario — ``random``,
    ``uniform``, ``integers``, ``choice``, ``normal`` and ``standard_normal`` — with numpy's
    signatures (array-valued ``low`` / ``high`` broadcast like numpy's, elements drawn in C
    order). Each value takes one gene: ``uniform`` is numpy's own formula on it (so fallback
    draws equal a stock generator's bit for bit), ``integers`` and ``choice`` take the
    quantile's bin, ``normal`` the inverse normal CDF of the quantile (the same distribution
    as numpy's, not the same numbers). Any other method fails loudly, naming it and ``owner``.

    Args:
        tape: the tape every draw comes from.
        owner: the environment drawing, as an unsupported method's error names it.
    """

    SUPPORTED = ("random", "uniform", "integers", "choice", "normal", "standard_normal")

    def __init__(self, tape: GeneTape, owner: str = "this environment") -> None:
        self.tape = tape
        self.owner = owner

    def _fill(
        self, size: int | tuple[int, ...] | None, draw: Callable[[], float]
    ) -> float | np.ndarray:
        if size is None:
            return draw()
        shape = (size,) if isinstance(size, int | np.integer) else tuple(size)
        count = int(np.prod(shape)) if shape else 1
        return np.array([draw() for _ in range(count)], dtype=np.float64).reshape(shape)

    def random(
        self, size: int | tuple[int, ...] | None = None, dtype: object = np.float64
    ) -> float | np.ndarray:
        """Quantiles in [0, 1), one gene each (numpy's ``Generator.random``).

        Args:
            size: the output's shape (None: one float).
            dtype: the array's dtype (ignored for one float).
        """
        value = self._fill(size, self.tape.quantile)
        return value if size is None else np.asarray(value, dtype=dtype)

    def uniform(
        self,
        low: float | np.ndarray = 0.0,
        high: float | np.ndarray = 1.0,
        size: int | tuple[int, ...] | None = None,
    ) -> float | np.ndarray:
        """Values in ``[low, high)``, one gene each (numpy's ``Generator.uniform``).

        Args:
            low: the lower end, a float or an array broadcast against ``high``.
            high: the upper end (exclusive), likewise.
            size: the output's shape (None: one float, or the broadcast shape of array ``low`` /
                ``high``).
        """
        if np.ndim(low) == 0 and np.ndim(high) == 0:
            low_f, high_f = float(low), float(high)
            return self._fill(size, lambda: self.tape.uniform(low_f, high_f))
        lows, highs = np.asarray(low, dtype=np.float64), np.asarray(high, dtype=np.float64)
        shape = np.broadcast_shapes(lows.shape, highs.shape) if size is None else size
        lows, highs = np.broadcast_to(lows, shape), np.broadcast_to(highs, shape)
        values = [
            self.tape.uniform(float(a), float(b))
            for a, b in zip(lows.flat, highs.flat, strict=True)
        ]
        return np.array(values, dtype=np.float64).reshape(shape)

    def integers(
        self,
        low: int,
        high: int | None = None,
        size: int | tuple[int, ...] | None = None,
        dtype: object = np.int64,
        endpoint: bool = False,
    ) -> int | np.ndarray:
        """Integers in ``[low, high)`` (``[low, high]`` with ``endpoint``), one gene each (numpy's
        ``Generator.integers``; scalar bounds only).

        Args:
            low: the lowest integer (the range is ``[0, low)`` where ``high`` is None).
            high: one past the highest integer (None: see ``low``).
            size: the output's shape (None: one int).
            dtype: the array's dtype (ignored for one int).
            endpoint: ``high`` is included.
        """
        if high is None:
            low, high = 0, low
        lo, hi = int(low), int(high) + (1 if endpoint else 0)
        if size is None:
            return self.tape.integers(lo, hi)
        values = self._fill(size, lambda: float(self.tape.integers(lo, hi)))
        return np.asarray(values, dtype=dtype)

    def choice(
        self,
        a: Sequence[object] | int | np.ndarray,
        size: int | tuple[int, ...] | None = None,
        replace: bool = True,
        p: Sequence[float] | np.ndarray | None = None,
    ) -> object:
        """Elements of ``a``, one gene each (numpy's ``Generator.choice``; with replacement only).

        Args:
            a: the options, or an int ``n`` for ``arange(n)``.
            size: the output's shape (None: one element).
            replace: must be True where ``size`` is given (AttributeError otherwise: the tape draws
                with replacement only).
            p: the options' probabilities (normalised to sum to 1; None: all equal).
        """
        options = np.arange(a) if isinstance(a, int | np.integer) else a
        if not replace and size is not None:
            raise AttributeError(
                f"{self.owner} calls np_random.choice(replace=False) while drawing its scenario; "
                "the gene tape draws with replacement only"
            )
        if p is None:
            if size is None:
                return self.tape.choice(options)  # type: ignore[arg-type]
            index = self._fill(size, lambda: float(self.tape.integers(0, len(options))))
            return np.asarray(options)[np.asarray(index, dtype=np.int64)]
        cumulative = np.cumsum(np.asarray(p, dtype=np.float64))
        cumulative /= cumulative[-1]

        def pick() -> float:
            return float(min(np.searchsorted(cumulative, self.tape.quantile(), side="right"),
                             len(options) - 1))  # fmt: skip

        if size is None:
            return options[int(pick())]
        return np.asarray(options)[np.asarray(self._fill(size, pick), dtype=np.int64)]

    def standard_normal(
        self, size: int | tuple[int, ...] | None = None, dtype: object = np.float64
    ) -> float | np.ndarray:
        """Standard normal values, the inverse normal CDF of one gene each (numpy's
        ``Generator.standard_normal``).

        Args:
            size: the output's shape (None: one float).
            dtype: the array's dtype (ignored for one float).
        """
        value = self._fill(size, lambda: _inverse_normal(self.tape.quantile()))
        return value if size is None else np.asarray(value, dtype=dtype)

    def normal(
        self,
        loc: float | np.ndarray = 0.0,
        scale: float | np.ndarray = 1.0,
        size: int | tuple[int, ...] | None = None,
    ) -> float | np.ndarray:
        """Normal values ``loc + scale · z``, ``z`` the inverse normal CDF of one gene each (numpy's
        ``Generator.normal``).

        Args:
            loc: the mean, a float or an array broadcast against ``scale``.
            scale: the standard deviation, likewise.
            size: the output's shape (None: one float, or the broadcast shape of array ``loc`` /
                ``scale``).
        """
        if np.ndim(loc) == 0 and np.ndim(scale) == 0 and size is None:
            return float(loc) + float(scale) * _inverse_normal(self.tape.quantile())
        locs, scales = np.asarray(loc, dtype=np.float64), np.asarray(scale, dtype=np.float64)
        shape = np.broadcast_shapes(locs.shape, scales.shape) if size is None else size
        z = np.asarray(self.standard_normal(shape), dtype=np.float64)
        return np.broadcast_to(locs, shape) + np.broadcast_to(scales, shape) * z

    def __getattr__(self, name: str) -> object:
        raise AttributeError(
            f"{self.owner} calls np_random.{name} while drawing its scenario; the gene tape "
            f"supports {', '.join(self.SUPPORTED)}"
        )


def _inverse_normal(q: float) -> float:
    """Φ⁻¹(q), with q = 0 (a quantile the tape can give) mapped to the smallest double above."""
    return float(ndtri(max(q, 5e-324)))
