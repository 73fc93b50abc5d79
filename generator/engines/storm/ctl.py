"""Non-probabilistic CTL (``E [ ψ ]``, ``A [ ψ ]``) by graph algorithms, as PRISM does it.

The transition relation is the model's (every choice of an MDP; deadlocks carry Storm's
self-loops, as PRISM's ``-fixdl`` default). Existential operators are fixpoints:
``E X φ`` (a successor in φ), ``E [φ U ψ]`` (least fixpoint), ``E G φ`` (greatest fixpoint,
an infinite path in φ); bounded operators are refused, as PRISM refuses them. Universal
ones are their duals: ``A X φ = ¬E X ¬φ``, ``A G φ = ¬E F ¬φ``, ``A F φ = ¬E G ¬φ``,
``A [φ U ψ] = ¬E [¬ψ U (¬φ ∧ ¬ψ)] ∧ ¬E G ¬ψ``; ``W`` and ``R`` via ``φ W ψ = ¬(¬ψ U (¬φ ∧ ¬ψ))``
and ``φ R ψ = ¬(¬φ U ¬ψ)`` with E and A swapped.
"""

from __future__ import annotations

from typing import Any

from generator.props.prism_lang import PathQuant, Temporal


def _neg(v: list[bool]) -> list[bool]:
    return [not x for x in v]


def _and(a: list[bool], b: list[bool]) -> list[bool]:
    return [x and y for x, y in zip(a, b)]


def ex(succ: list[list[int]], phi: list[bool]) -> list[bool]:
    return [any(phi[t] for t in ts) for ts in succ]


def eu(succ: list[list[int]], phi: list[bool], psi: list[bool]) -> list[bool]:
    """E [φ U ψ]: least fixpoint."""
    sat = list(psi)
    while True:
        new = [sat[s] or (phi[s] and any(sat[t] for t in succ[s])) for s in range(len(succ))]
        if new == sat:
            return sat
        sat = new


def eg(succ: list[list[int]], phi: list[bool]) -> list[bool]:
    """E [G φ]: greatest fixpoint (an infinite path inside φ)."""
    sat = list(phi)
    while True:
        new = [sat[s] and any(sat[t] for t in succ[s]) for s in range(len(succ))]
        if new == sat:
            return sat
        sat = new


def _bool_vector(evaluator: Any, node: Any) -> list[bool]:
    v = evaluator.vector(node)
    if not all(isinstance(x, bool) for x in v):
        raise ValueError("CTL operands must be Boolean state formulas")
    return v


def exists(evaluator: Any, t: Temporal) -> list[bool]:
    succ = evaluator.successors()
    n = len(succ)
    right = _bool_vector(evaluator, t.right) if t.right is not None else [True] * n
    left = _bool_vector(evaluator, t.left) if t.left is not None else [True] * n
    if t.op == "X":
        return ex(succ, right)
    if t.op == "F":
        return eu(succ, [True] * n, right)
    if t.op == "U":
        return eu(succ, left, right)
    if t.op == "G":
        return eg(succ, right)
    if t.op == "W":  # E[φ W ψ] = E[φ U ψ] ∨ E G φ
        return [a or b for a, b in zip(eu(succ, left, right), eg(succ, left))]
    if t.op == "R":  # E[φ R ψ] = E[ψ W (φ ∧ ψ)]
        both = _and(left, right)
        return [a or b for a, b in zip(eu(succ, right, both), eg(succ, right))]
    raise ValueError(f"CTL operator {t.op}")


def forall(evaluator: Any, t: Temporal) -> list[bool]:
    succ = evaluator.successors()
    n = len(succ)
    right = _bool_vector(evaluator, t.right) if t.right is not None else [True] * n
    left = _bool_vector(evaluator, t.left) if t.left is not None else [True] * n
    if t.op == "X":
        return _neg(ex(succ, _neg(right)))
    if t.op == "G":
        return _neg(eu(succ, [True] * n, _neg(right)))
    if t.op == "F":
        return _neg(eg(succ, _neg(right)))
    if t.op == "U":  # ¬E[¬ψ U (¬φ∧¬ψ)] ∧ ¬E G ¬ψ
        bad = eu(succ, _neg(right), _and(_neg(left), _neg(right)))
        return _and(_neg(bad), _neg(eg(succ, _neg(right))))
    if t.op == "W":  # A[φ W ψ] = ¬E[¬ψ U (¬φ ∧ ¬ψ)]
        return _neg(eu(succ, _neg(right), _and(_neg(left), _neg(right))))
    if t.op == "R":  # A[φ R ψ] = ¬E[¬φ U ¬ψ]
        return _neg(eu(succ, _neg(left), _neg(right)))
    raise ValueError(f"CTL operator {t.op}")


def check(evaluator: Any, q: PathQuant) -> list[bool]:
    t = q.path
    assert isinstance(t, Temporal)
    return exists(evaluator, t) if q.kind == "E" else forall(evaluator, t)
