"""Exact rational functions of one parameter, from the text of Storm's parametric results.

:meth:`StormEngine.check_parametric` answers with the text of a rational function, e.g.
``(3*p^2+(-1)*p+1)/(4)``. :class:`RationalFunction` evaluates that text *exactly* with
:class:`fractions.Fraction` (Python's own AST, no ``eval``), reports the degrees of its
numerator and denominator (via ``numpy.polynomial`` with Fraction coefficients) and finds the
sub-intervals where it is at least a level.
"""

from __future__ import annotations

__all__ = ["RationalFunction"]

import ast
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

from numpy.polynomial import Polynomial

_OPS = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b, ast.Mult: lambda a, b: a * b}


def _tree(text: str, var: str) -> ast.expr:
    """The expression tree, checked to use only integers, ``var``, + - * / and ^ (integer powers)."""
    try:
        tree = ast.parse(text.replace("^", "**"), mode="eval").body
    except SyntaxError:
        raise ValueError(f"cannot read the rational function {text!r}") from None
    for node in ast.walk(tree):
        ok = (
            isinstance(
                node,
                (ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow, ast.USub, ast.UAdd, ast.BinOp, ast.UnaryOp, ast.Load),
            )
            or (isinstance(node, ast.Constant) and type(node.value) is int)
            or (isinstance(node, ast.Name) and node.id == var)
        )
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow):
            ok = isinstance(node.right, ast.Constant) and type(node.right.value) is int and node.right.value >= 0
        if not ok:
            raise ValueError(f"cannot read the rational function {text!r} near {ast.unparse(node)[:40]!r}")
    return tree


def _eval(node: ast.expr, var: str, x: Any) -> Any:
    """The expression at ``x`` (a Fraction, or a Polynomial in the variable)."""
    if isinstance(node, ast.Constant) and isinstance(node.value, int) and not isinstance(node.value, bool):
        return Fraction(node.value)
    if isinstance(node, ast.Name) and node.id == var:
        return x
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        v = _eval(node.operand, var, x)
        return -v if isinstance(node.op, ast.USub) else v
    if isinstance(node, ast.BinOp):
        a, b = _eval(node.left, var, x), _eval(node.right, var, x)
        if type(node.op) in _OPS:
            return _OPS[type(node.op)](a, b)
        if isinstance(node.op, ast.Div) and isinstance(b, Fraction) and b != 0:
            return a / b
        if isinstance(node.op, ast.Pow) and isinstance(b, Fraction) and b.denominator == 1 and b >= 0:
            return a ** int(b)
    raise ValueError(f"cannot read the rational function near {ast.unparse(node)[:80]!r}")


def _degree(node: ast.expr, var: str) -> int:
    x = Polynomial([Fraction(0), Fraction(1)])
    v = _eval(node, var, x)
    return int(v.trim().degree()) if isinstance(v, Polynomial) else 0


@dataclass(frozen=True)
class RationalFunction:
    """``text`` (Storm's ``(num)/(den)`` or a polynomial) as an exact function of ``var``."""

    text: str
    var: str = "p"

    def __post_init__(self) -> None:
        object.__setattr__(self, "_node", _tree(self.text, self.var))  # parsed once; a bad text fails here

    def __call__(self, p: Fraction | float | int | str) -> Fraction:
        x = Fraction(repr(p)) if isinstance(p, float) else Fraction(p)
        return Fraction(_eval(self._node, self.var, x))  # type: ignore[attr-defined]

    @property
    def degree(self) -> tuple[int, int]:
        """(degree of the numerator, degree of the denominator) as Storm wrote them."""
        node = self._node  # type: ignore[attr-defined]
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Div):
            return _degree(node.left, self.var), _degree(node.right, self.var)
        return _degree(node, self.var), 0

    def level_set(
        self,
        level: float | Fraction,
        *,
        grid: int = 1000,
        tol: Fraction = Fraction(1, 10**10),
        lo: Fraction = Fraction(0),
        hi: Fraction = Fraction(1),
    ) -> list[tuple[float, float]]:
        """Intervals of [lo, hi] where f(p) >= level: sign changes on a grid of ``grid``
        steps, refined by exact bisection to ``tol`` (a double root between two grid points
        with no sign change would be missed)."""
        lev = Fraction(repr(level)) if isinstance(level, float) else Fraction(level)
        pts = [lo + (hi - lo) * Fraction(k, grid) for k in range(grid + 1)]
        ok = [self(p) >= lev for p in pts]
        out: list[tuple[float, float]] = []
        start: Fraction | None = pts[0] if ok[0] else None
        for i in range(1, len(pts)):
            if ok[i] == ok[i - 1]:
                continue
            a, b = pts[i - 1], pts[i]
            while b - a > tol:
                mid = (a + b) / 2
                if (self(mid) >= lev) == ok[i - 1]:
                    a = mid
                else:
                    b = mid
            cross = (a + b) / 2
            if ok[i]:
                start = cross
            elif start is not None:
                out.append((float(start), float(cross)))
                start = None
        if start is not None:
            out.append((float(start), float(hi)))
        return out
