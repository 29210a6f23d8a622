"""Exact reference computations shared by the tests (definitions, not library code)."""

from __future__ import annotations

from fractions import Fraction
from math import comb

import flint


def bern_to_monomial(c) -> list[Fraction]:
    """Monomial coefficients of the Bernstein polynomial ``c``, straight from the definition."""
    n = len(c) - 1
    a = [Fraction(0)] * (n + 1)
    for k, ck in enumerate(c):
        ck = Fraction(ck) if isinstance(ck, int | Fraction) else Fraction(float(ck))
        for j in range(n - k + 1):
            a[k + j] += ck * comb(n, k) * comb(n - k, j) * (-1) ** j
    return a


def holds(ball, q) -> bool:
    """Whether the arb ``ball`` contains the exact rational ``q`` (converted at 4096 bits, so
    that the conversion's own rounding does not matter)."""
    q = Fraction(q)
    saved = flint.ctx.prec
    flint.ctx.prec = 4096
    try:
        return bool(ball.contains(flint.arb(flint.fmpq(q.numerator, q.denominator))))
    finally:
        flint.ctx.prec = saved
