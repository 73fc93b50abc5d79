"""Exact decimal probabilities.

stormpy's float builder reads decimals by truncation and rejects rows whose double sum
is not exactly 1; its exact builder checks sums in rationals. So every probability the
toolkit writes is a Fraction with a fixed power-of-ten denominator and every row sums to
exactly 1 (largest-remainder rounding). Python code uses the same Fractions (as floats),
so the PRISM model and the Python strategies see identical numbers.
"""

from __future__ import annotations

__all__ = ["fmt", "quantise_prob", "quantise_row", "split_between"]

from generator.tolerances import QUANTISE_GUARD, ROUNDING_GUARD
import functools
from decimal import Decimal, localcontext
from fractions import Fraction
from typing import Sequence

import numpy as np


def quantise_row(row: Sequence[float], denominator: int) -> tuple[Fraction, ...]:
    """Round a probability vector to multiples of 1/denominator summing exactly to 1.

    Largest-remainder method: floor every entry, then give the missing units to the
    entries with the largest remainders (ties: lower index). The maximum change of any
    entry is below 1/denominator.
    """
    arr = np.asarray(row, dtype=float)
    if arr.ndim != 1 or arr.size == 0 or np.any(arr < -ROUNDING_GUARD) or not np.isfinite(arr).all():
        raise ValueError(f"not a probability vector: {row!r}")
    total = arr.sum()
    if total <= 0:
        raise ValueError(f"probability vector sums to {total}")
    scaled = arr / total * denominator
    base = np.floor(scaled + QUANTISE_GUARD).astype(np.int64)
    missing = denominator - int(base.sum())
    rema = scaled - base
    order = sorted(range(arr.size), key=lambda i: (-rema[i], i))
    for i in order[:missing]:
        base[i] += 1
    if missing < 0:  # only through the QUANTISE_GUARD; take units back from the smallest remainders
        for i in sorted(range(arr.size), key=lambda i: (rema[i], i))[:-missing]:
            base[i] -= 1
    return tuple(Fraction(int(b), denominator) for b in base)


def quantise_prob(x: float, denominator: int) -> Fraction:
    """Round one probability to the nearest multiple of 1/denominator (kept in [0, 1])."""
    return min(Fraction(1), max(Fraction(0), Fraction(round(x * denominator), denominator)))


def split_between(value: float, lo: float, hi: float, denominator: int) -> Fraction:
    """Weight w on `hi` so that (1-w)*lo + w*hi ~ value (mean-preserving rounding)."""
    if hi <= lo:
        return Fraction(0)
    return quantise_prob((value - lo) / (hi - lo), denominator)


@functools.lru_cache(maxsize=65536, typed=True)
def fmt(q: Fraction) -> str:
    """Exact decimal text of a Fraction with a terminating expansion, else "a/b" (memoised:
    a model's tables repeat the same few multiples of 1/denominator thousands of times)."""
    d = q.denominator
    for f in (2, 5):
        while d % f == 0:
            d //= f
    if d != 1:
        return f"{q.numerator}/{q.denominator}"
    with localcontext() as ctx:
        ctx.prec = 60
        text = format(Decimal(q.numerator) / Decimal(q.denominator), "f")
    if "." in text:
        text = text.rstrip("0").rstrip(".")
    return text
