"""The compact DTMC: the sweep runner's fast form (an engine wrapper).

The full DTMC counts rounds (`r`), so its state space is N times that of one round. Every
path of it reaches "end" at exactly step K = 1 + 3N (one start step, three steps per
round) and stays there, and r is a function of the step count. Forgetting r gives the
compact model: the same chain for steps 0..K, with about N times fewer states. A property
of the full model is translated into an exactly equal one of the compact model
(:mod:`generator.engines.compact_translate`: conditions on r become step windows, unbounded
operators are bounded by K, G becomes 1 - F, rewards become C<=k / I=k); every property
outside the translated fragment is checked on the full model, which is then built once for
all of them. The translation is tested property by property against the full model in
exact arithmetic (tests/engines/test_compact.py).
"""

from __future__ import annotations

import dataclasses
from fractions import Fraction
from pathlib import Path
from typing import Any, Mapping, Sequence

from generator.engines.base import CheckRun, PropertyResult, withdrawn_at_bound
from generator.engines.compact_translate import (
    INSTANT_REWARDS,
    Translation,
    Untranslatable,
    model_facts,
    reward_blocks,
    translate_property,
)
from generator.errors import EngineError
from generator.props.files import expand_property_text
from generator.props.pctl import classify

__all__ = ["INSTANT_REWARDS", "Translation", "check_with_compact", "plan", "reward_blocks", "translate"]


def translate(text: str, horizon: int, full_model_text: str, compact_model_text: str | None = None) -> str | None:
    """The compact-form text of a property whose value is the same number, or None (a
    property that needs the full model, or whose compact value is a complement: see
    :func:`plan`)."""
    t = plan(text, full_model_text, compact_model_text, horizon=horizon)
    return t.text if t is not None and not t.complement else None


def plan(
    text: str, full_model_text: str, compact_model_text: str | None = None, *, horizon: int | None = None
) -> Translation | None:
    """How a property of the full model is checked on the compact one (None: full model)."""
    try:
        facts = model_facts(full_model_text, compact_model_text)
    except Untranslatable:
        return None
    if horizon is not None and horizon != facts.horizon:
        return None
    return translate_property(text, facts)


def _complement(r: PropertyResult) -> PropertyResult:
    """The result of 1 - (the compact value): G phi from F !phi."""
    if r.error is not None or isinstance(r.value, bool) or r.value is None:
        return r
    exact = r.exact
    if exact is not None and r.kind == "exact":
        exact = str(1 - Fraction(exact))
    return dataclasses.replace(
        r,
        value=1 - r.value,
        exact=exact,
        lower=None if r.upper is None else 1 - r.upper,
        upper=None if r.lower is None else 1 - r.lower,
    )


_FULL_FOR_QUALITATIVE = (
    "checked on the full model: a bound of 0 or 1 on an unbounded path, which the full model "
    "decides by prob0/prob1 precomputation; on the compact form the path is step-bounded and "
    "this engine would compare a float with the bound"
)


_FULL_AT_BOUND = "checked on the full model"


def _unbounded(text: str) -> bool:
    """No step bound on the property's own path (``F "end"``, not ``F<=k``/``C<=k``): the
    full model can then decide what the compact form's step-bounded version could not."""
    q = classify(text)
    return q.path is not None and q.path.unbounded


def check_with_compact(
    engine: Any,
    *,
    full_path: Path,
    full_text: str,
    compact_path: Path,
    horizon: int,
    properties: Sequence[Any],
    constants: Mapping[str, Any],
    exact: bool = False,
    compact_text: str | None = None,
) -> CheckRun:
    """Check every property, translated ones on the compact model and the rest on the full
    one (one build for all of them), and merge the answers in the original order under
    their original texts. A bound of 0 or 1 on an unbounded path goes to the full model unless
    the engine decides such bounds by graph analysis (``engine.qualitative_by_graph``, Storm:
    engines/storm/qualitative.py), so it never flips at 1 - 1e-16 on the compact form."""
    ctext = compact_text if compact_text is not None else Path(compact_path).read_text()
    try:
        facts = model_facts(full_text, ctext)
        if facts.horizon != horizon:
            facts = None
    except Untranslatable:
        facts = None
    plans = []
    to_full: set[str] = set()  # translatable, but a bound of 0 or 1 this engine would compare as a float
    by_graph = getattr(engine, "qualitative_by_graph", False)
    for p in properties:
        t = None
        if facts is not None:
            t = translate_property(expand_property_text(p, constants=constants), facts)
            if t is not None and t.qualitative_unbounded and not by_graph:
                t = None  # see Translation.qualitative_unbounded: the full model decides it
                to_full.add(p.name)
        plans.append((p, t))
    cprops = [dataclasses.replace(p, text=t.text, declarations=()) for p, t in plans if t]
    fprops = [p for p, t in plans if t is None]
    run_c = engine.check(model=compact_path, properties=cprops, constants=constants, exact=exact) if cprops else None
    run_f = engine.check(model=full_path, properties=fprops, constants=constants, exact=exact) if fprops else None
    # a verdict PRISM withdrew on the compact form (value at the bound; its exact engine has no
    # bounded until) is asked again on the full model, where the path is unbounded
    retry = [
        p
        for p, t in plans
        if t and run_c is not None and withdrawn_at_bound(run_c.result(p.name)) and _unbounded(p.text)
    ]
    run_r = None
    if retry:
        try:
            run_r = engine.check(model=full_path, properties=retry, constants=constants, exact=exact)
        except EngineError:  # the withdrawn verdicts stand
            retry = []
    retried = {p.name for p in retry}
    results = []
    for p, t in plans:
        if t and run_r is not None and p.name in retried:
            r = run_r.result(p.name)
            note = f"the compact form's value is at the bound: {_FULL_AT_BOUND}"
            results.append(dataclasses.replace(r, note=f"{r.note}; {note}" if r.note else note))
        elif t:
            assert run_c is not None
            r = run_c.result(p.name)
            if t.complement:
                r = _complement(r)
            value_complement = t.complement and not isinstance(r.value, bool)  # a bound: flipped in t.text
            note = f"checked on the compact form as {'1 - ' if value_complement else ''}{t.text} ({t.rule})"
            results.append(dataclasses.replace(r, text=p.text, note=f"{r.note}; {note}" if r.note else note))
        else:
            assert run_f is not None
            r = run_f.result(p.name)
            if p.name in to_full:
                r = dataclasses.replace(
                    r, note=f"{r.note}; {_FULL_FOR_QUALITATIVE}" if r.note else _FULL_FOR_QUALITATIVE
                )
            results.append(r)
    built = run_c or run_f
    assert built is not None
    notes = [
        f"compact form {compact_path.name}: {run_c.states} states, {run_c.transitions} "
        f"transitions, {len(cprops)} properties"
        if run_c
        else "compact form: not used",
        f"full form {full_path.name}: {run_f.states} states, {run_f.transitions} transitions, {len(fprops)} properties"
        if run_f
        else "full form: not built",
    ]
    if run_r is not None:
        notes.append(
            f"full form {full_path.name}: {run_r.states} states, {len(retry)} "
            "properties at their bound on the compact form asked again"
        )
    return CheckRun(
        engine=built.engine,
        engine_version=built.engine_version,
        constants=dict(built.constants),
        states=built.states,
        transitions=built.transitions,
        choices=built.choices,
        observations=built.observations,
        build_seconds=sum(r.build_seconds for r in (run_c, run_f, run_r) if r),
        results=tuple(results),
        model_type=built.model_type,
        precision=built.precision,
        notes=tuple(notes) + tuple(n for r in (run_c, run_f, run_r) if r for n in r.notes),
    )
