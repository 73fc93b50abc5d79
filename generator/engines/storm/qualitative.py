"""Probability bounds of 0 or 1 decided by graph analysis, never by comparing a float.

Whether ``P>=1``, ``P>0``, ``P<1`` or ``P<=0`` holds depends only on which transitions
exist, not on their probabilities. Comparing a computed float with 0 or 1 is fragile: the
compact DTMC's ``P>=1 [ F[301,301] true ]`` (the fast form of the full model's
``P>=1 [ F "end" ]``) comes out as 1 - 1.1e-14 in Storm's step-bounded iteration, so the
float comparison says false, while the full model's unbounded ``F`` (Storm's prob0/prob1
precomputation) says true. Here the bound is decided on the graph:

* unbounded ``phi U psi`` / ``F psi``: Storm's own prob0/prob1 state sets
  (``perform_prob01``; ``perform_prob01_max``/``_min`` for ``Pmax``/``Pmin`` on an MDP);
* step-bounded ``phi U[a,b] psi`` (``U<=b``, ``U<b``) on a DTMC: backward induction over
  the steps on Boolean vectors (some successor / every successor), since the event is
  decided within the first b steps and every finite path of a DTMC has positive
  probability;
* ``P>=0``, ``P<=1`` hold and ``P<0``, ``P>1`` fail for any property: a probability lies in
  [0, 1] (a float value can be 1 + 2e-16).

Anything else (reward bounds, CTMCs' time bounds, bounded until on an MDP, X and G, which
stormpy 2.0.0 does not expose, reward-bounded until, a bound that is not 0 or 1) returns
None and is checked numerically (plain.py: the value's bounds, exact arithmetic at the bound). The
state sets phi and psi are Storm's truth vectors (a nested operator inside them is decided
by Storm). Works on float and exact (Rational) models alike.
"""

from __future__ import annotations

import re
from fractions import Fraction
from typing import Any

import numpy as np
from scipy import sparse

from generator.engines.base import PropertyResult
from generator.engines.storm.plan import Prepared

_COMPARISONS = {"GEQ": ">=", "GREATER": ">", "LEQ": "<=", "LESS": "<"}

_TRIVIAL = {(">=", 0): True, ("<=", 1): True, ("<", 0): False, (">", 1): False}
"""Bounds that every probability meets (or none does)."""

_QUALITATIVE = {
    (">=", 1): ("one", True),
    ("<", 1): ("one", False),
    (">", 0): ("positive", True),
    ("<=", 0): ("positive", False),
}
"""Bound -> (the graph question, whether the bound holds when its answer is yes)."""

_STEP_BOUNDS = re.compile(r"^U(?:\[(\d+), (\d+)\]|(<=|<)(\d+))$")


def qualitative_bound(prop: Any) -> tuple[str, Fraction] | None:
    """``(comparison, threshold)`` of a top-level P bound of 0 or 1, else None."""
    f = prop.get_raw_formula()
    if not f.is_probability_operator_formula or not f.has_bound:
        return None
    threshold = (
        Fraction(str(f.threshold_expr.evaluate_as_rational()))
        if hasattr(f, "threshold_expr")
        else Fraction(repr(float(f.threshold)))
    )
    cmp = _COMPARISONS.get(str(f.comparison_type).split(".")[-1])
    if cmp is None or threshold not in (0, 1):
        return None
    return cmp, threshold


def decide(stormpy: Any, built: Any, p: Prepared, prop: Any) -> PropertyResult | None:
    """The truth of a top-level P bound of 0 or 1 (in every initial state, as PRISM) from
    the model's graph, or None."""
    decided = satisfying_states(stormpy, built, prop)
    if decided is None:
        return None
    states, how = decided
    return PropertyResult(
        name=p.prop.name,
        text=p.prop.text,
        error=None,
        seconds=0.0,
        exact=None,
        lower=None,
        upper=None,
        kind="exact",
        note=how,
        value=all(bool(states[int(s)]) for s in built.initial_states),
    )


def satisfying_states(stormpy: Any, built: Any, prop: Any) -> tuple[np.ndarray, str] | None:
    """Per state: does the P bound of 0 or 1 hold (decided on the graph), with a note saying
    how; None when it is not such a bound or the graph cannot decide it here."""
    bound = qualitative_bound(prop)
    if bound is None:
        return None
    cmp, threshold = bound
    if (cmp, int(threshold)) in _TRIVIAL:
        return (
            np.full(built.nr_states, _TRIVIAL[(cmp, int(threshold))]),
            f"P{cmp}{threshold} holds for every probability or for none: decided without computing the value",
        )
    question, holds_if_yes = _QUALITATIVE[(cmp, int(threshold))]
    answers = _graph_answer(stormpy, built, prop.get_raw_formula(), question)
    if answers is None:
        return None
    states, how = answers
    what = "probability 1" if question == "one" else "positive probability"
    return (
        states if holds_if_yes else ~states,
        f"bound {cmp} {threshold} decided by graph analysis ({what}: {how}), no floating-point comparison",
    )


def _graph_answer(stormpy: Any, built: Any, f: Any, question: str) -> tuple[np.ndarray, str] | None:
    """Per state: does the path formula hold with probability 1 / with positive probability?"""
    model_type = str(built.model_type).split(".")[-1]
    path = f.subformula
    if path.is_eventually_formula and not path.is_bounded_until_formula:
        phi = np.ones(built.nr_states, dtype=bool)
        psi = _truth(stormpy, built, path.subformula)
        lo, hi = 0, None
    elif path.is_until_formula or path.is_bounded_until_formula:
        if path.is_bounded_until_formula and (path.is_multi_dimensional or model_type != "DTMC"):
            return None
        steps = _steps(path) if path.is_bounded_until_formula else None
        if path.is_bounded_until_formula and steps is None:
            return None
        lo, hi = steps if steps is not None else (0, None)
        phi = _truth(stormpy, built, path.left_subformula)
        psi = _truth(stormpy, built, path.right_subformula)
    else:
        return None
    if model_type == "MDP":
        if not f.has_optimality_type:
            return None
        maximise = f.optimality_type == stormpy.developer.OptimizationDirection.MAXIMIZE
        prob01 = stormpy.developer.perform_prob01_max if maximise else stormpy.developer.perform_prob01_min
        how = f"Storm's prob0/prob1 {'max' if maximise else 'min'} states"
    elif model_type == "DTMC":
        prob01, how = stormpy.developer.perform_prob01, "Storm's prob0/prob1 states"
    else:
        return None
    if hi is None:  # unbounded phi U psi
        prob0, prob1 = prob01(built, _bitvector(stormpy, phi), _bitvector(stormpy, psi))
        states = _array(prob1, built.nr_states) if question == "one" else ~_array(prob0, built.nr_states)
        return states, how
    graph = _graph(built)
    step = _every_successor if question == "one" else _some_successor
    target = psi.copy()  # phi U[lo,hi] psi: the last hi - lo steps first
    for _ in range(hi - lo):
        target = psi | (phi & step(graph, target))
    for _ in range(lo):  # then lo steps on which phi must hold
        target = phi & step(graph, target)
    return target, f"step-bounded induction over steps {lo}..{hi}"


def _steps(path: Any) -> tuple[int, int] | None:
    """Discrete step window [lo, hi] of a bounded until, parsed from Storm's text
    ``left U<bound> right`` (stormpy has no accessor for the lower bound); None for a lower
    bound alone (the planner writes F>=k as X...X F, which stormpy does not expose)."""
    text, left, right = str(path), str(path.left_subformula), str(path.right_subformula)
    if not (text.startswith(left) and text.endswith(right)):
        return None
    m = _STEP_BOUNDS.match(text[len(left) : len(text) - len(right)].strip())
    if m is None:
        return None
    if m.group(1) is not None:
        lo, hi = int(m.group(1)), int(m.group(2))
    else:
        op, k = m.group(3), int(m.group(4))
        lo, hi = (0, k) if op == "<=" else (0, k - 1)
    if hi < lo:
        return None
    return lo, hi


def _truth(stormpy: Any, built: Any, formula: Any) -> np.ndarray:
    res = stormpy.model_checking(built, formula)
    return _array(res.get_truth_values_vector(), built.nr_states)


def _array(bits: Any, n: int) -> np.ndarray:
    out = np.zeros(n, dtype=bool)
    out[list(bits)] = True
    return out


def _bitvector(stormpy: Any, values: np.ndarray) -> Any:
    bv = stormpy.developer.storage.BitVector(len(values), False)
    for s in np.flatnonzero(values):
        bv.set(int(s), True)
    return bv


def _graph(built: Any) -> sparse.csr_matrix:
    """State -> successor adjacency (transitions with a nonzero probability) of a DTMC."""
    m = built.transition_matrix
    rows, cols = [], []
    for s in range(built.nr_states):
        for e in m.get_row(s):
            v = e.value() if callable(e.value) else e.value  # a method on float models, a Rational on exact ones
            if v != 0:
                rows.append(s)
                cols.append(e.column)
    n = built.nr_states
    return sparse.csr_matrix((np.ones(len(rows), dtype=np.int32), (rows, cols)), shape=(n, n))


def _every_successor(graph: sparse.csr_matrix, target: np.ndarray) -> np.ndarray:
    return (graph @ (~target).astype(np.int32)) == 0


def _some_successor(graph: sparse.csr_matrix, target: np.ndarray) -> np.ndarray:
    return (graph @ target.astype(np.int32)) > 0
