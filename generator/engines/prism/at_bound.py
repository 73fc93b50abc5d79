"""PRISM's threshold queries at their bound.

PRISM decides ``P<=0.3 [ F "t" ]`` by comparing its floating-point value with the bound, so a
value *at* the bound comes out either way: with transitions 0.1 and 0.2 into "t" PRISM
computes 0.30000000000000004 and answers false, where the exact value 3/10 satisfies the
bound. Storm's path decides such a case from the value's sound interval and then in exact
arithmetic (storm/plain.py); this is the same for PRISM:

* a probability bound that holds or fails whatever the value (``P>=0``, ``P>1``) is decided
  so; a probability bound of 0 or 1 on an unbounded path is left to PRISM's graph
  precomputation (prob0/prob1), which does not compare a float;
* every other top-level ``P``/``R`` query with a numeric bound goes to PRISM together with its value
  form (``P=? [..]``; on an MDP ``Pmin=?`` for ``>``/``>=`` and ``Pmax=?`` for ``<``/``<=``,
  PRISM's meaning of a bound without min/max), in the same call;
* a verdict whose value lies within THRESHOLD_GUARD of the bound is decided again by PRISM's
  exact engine (``-exact``, rational arithmetic); where that engine cannot (bounded until,
  ``C<=k`` and ``I=k`` rewards), the verdict is withdrawn as UNSUPPORTED instead of reported.

Not for ``-exact`` runs (PRISM compares rationals there), simulation (an estimate with its
own confidence) or POMDPs (PRISM gives bounds, not a value).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

from generator.engines.base import AT_BOUND, UNSUPPORTED, CheckRun, PropertyResult
from generator.props import pctl
from generator.props.files import NamedProperty
from generator.tolerances import THRESHOLD_GUARD

GUARDED_TYPES = frozenset({"DTMC", "CTMC", "MDP", None})  # None: no keyword, PRISM's MDP
NONDETERMINISTIC = frozenset({"MDP", None})
COMPANION_NAME = "hrc_value_of_{}"


@dataclass(frozen=True)
class Companion:
    index: int  # the threshold query's position in the batch
    bound: float
    value: NamedProperty  # its value form, checked in the same PRISM call


def trivial(text: str) -> bool | None:
    """The truth of a probability bound that holds or fails whatever the value (``P>=0``,
    ``P<=1``: true; ``P<0``, ``P>1``: false), else None. PRISM compares even these with
    its float (1.0000000000000007 > 1)."""
    q = pctl.classify(text)
    if q.kind != "P" or q.name is not None or q.threshold_value is None:
        return None
    return {(">=", 0.0): True, ("<=", 1.0): True, ("<", 0.0): False, (">", 1.0): False}.get(
        (q.comparison or "", q.threshold_value)
    )


def companions(properties: Sequence[NamedProperty], model_type: str | None) -> list[Companion]:
    """The value forms of the batch's threshold queries (none for unguarded model types).
    Left out: trivial bounds (decided by :func:`trivial`), and a probability bound of 0 or 1
    on an unbounded path, which PRISM decides by graph precomputation (prob0/prob1), not by
    comparing a float."""
    if model_type not in GUARDED_TYPES:
        return []
    taken = {p.name for p in properties}
    out = []
    for k, prop in enumerate(properties):
        q = pctl.classify(prop.text)
        if not q.is_operator or q.name is not None or q.comparison in (None, "=?"):
            continue
        bound = q.threshold_value
        if bound is None or trivial(prop.text) is not None:
            continue
        if q.kind == "P" and bound in (0.0, 1.0) and q.path is not None and q.path.unbounded:
            continue
        direction = None
        if model_type in NONDETERMINISTIC:
            direction = "min" if q.comparison in (">", ">=") else "max"
        text = q.value_text(direction)
        if text is None:
            continue
        name = COMPANION_NAME.format(k)
        while name in taken:  # a user's property of that name
            name = f"_{name}"
        taken.add(name)
        out.append(Companion(k, bound, replace(prop, name=name, text=text, named=True, results=())))
    return out


def near(value: float, bound: float) -> bool:
    return abs(value - bound) <= THRESHOLD_GUARD * max(1.0, abs(bound))


def at_bound(run: CheckRun, n: int, comps: Sequence[Companion]) -> list[tuple[int, float]]:
    """(index, value) of the boolean verdicts of `run` whose value lies at their bound; the
    first n results are the batch's own, the rest the companions in order."""
    out = []
    for comp, value in zip(comps, run.results[n:]):
        verdict = run.results[comp.index]
        v = value.value
        if verdict.ok and isinstance(verdict.value, bool) and value.ok and isinstance(v, float) and near(v, comp.bound):
            out.append((comp.index, v))
    return out


def undecided(r: PropertyResult, value: float, bound: float, why: str) -> PropertyResult:
    for prefix in (UNSUPPORTED, "PRISM: "):
        why = why[len(prefix) :] if why.startswith(prefix) else why
    why = why.rstrip(".")
    return replace(
        r,
        value=None,
        exact=None,
        lower=None,
        upper=None,
        kind="numeric",
        note=None,
        error=f"{UNSUPPORTED}PRISM: the value {value:.17g} lies within "
        f"{THRESHOLD_GUARD:g} of the bound {bound:g}, {AT_BOUND}, and "
        f"PRISM's exact engine could not decide it ({why}); --engine storm "
        "decides it exactly",
    )


def decided_trivially(r: PropertyResult, truth: bool) -> PropertyResult:
    return replace(
        r,
        value=truth,
        exact=None,
        lower=None,
        upper=None,
        kind="exact",
        note="a probability lies in [0, 1]: the bound holds or fails whatever the value",
    )


def decided_exactly(r: PropertyResult, exact: PropertyResult, bound: float) -> PropertyResult:
    return replace(
        exact,
        name=r.name,
        text=r.text,
        seconds=r.seconds + exact.seconds,
        note=f"the value is at the bound {bound:g}: decided by PRISM's exact engine",
    )
