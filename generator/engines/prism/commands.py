"""What PRISM is given: ``-const`` specs for a sweep, the property file, the command line."""

from __future__ import annotations

__all__ = [
    "distinct",
    "CTMC_EPSILON",
    "model_type_keyword",
    "precision_args",
    "prism_const_specs",
    "prism_text",
    "write_property_file",
]

import math
import re
from collections.abc import Mapping, Sequence
from fractions import Fraction
from pathlib import Path

from generator.engines.prism.stdout import constants_close
from generator.props import pctl
from generator.props.constants import format_constant_value
from generator.props.files import Declaration, NamedProperty, inline_formulas
from generator.props.prism_lexer import identifiers

# --- constants → -const ----------------------------------------------------------------------------


def prism_const_specs(bindings: Sequence[Mapping[str, object]]) -> list[tuple[str, list[Mapping[str, object]]]]:
    """``-const`` arguments covering ``bindings``: one range spec when the bindings are a
    product of arithmetic progressions (the usual sweep), else one spec per binding."""
    if not bindings:
        return []
    names = list(bindings[0])
    if all(list(b) == names for b in bindings) and names:
        columns: dict[str, list[object]] = {n: [] for n in names}
        for b in bindings:
            for n in names:
                if not any(_same(b[n], v) for v in columns[n]):
                    columns[n].append(b[n])
        size = math.prod(len(v) for v in columns.values())
        parts = [_progression(n, columns[n]) for n in names]
        if size == len(bindings) and all(p is not None for p in parts):
            return [(",".join(p for p in parts if p is not None), list(bindings))]
    return [(",".join(f"{k}={format_constant_value(v)}" for k, v in b.items()), [b]) for b in bindings]


def _same(a: object, b: object) -> bool:
    return type(a) is type(b) and a == b if isinstance(a, bool) or isinstance(b, bool) else constants_close(a, b)


def _progression(name: str, values: list[object]) -> str | None:
    if len(values) == 1:
        return f"{name}={format_constant_value(values[0])}"
    if any(isinstance(v, bool) for v in values):
        return None
    try:
        fr = sorted(Fraction(repr(v)) if isinstance(v, float) else Fraction(v) for v in values)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None
    step = fr[1] - fr[0]
    if step <= 0 or any(fr[k + 1] - fr[k] != step for k in range(len(fr) - 1)):
        return None
    fmt = format_constant_value
    if step == 1:
        return f"{name}={fmt(fr[0])}:{fmt(fr[-1])}"
    return f"{name}={fmt(fr[0])}:{fmt(step)}:{fmt(fr[-1])}"


def _used_declarations(properties: Sequence[NamedProperty]) -> list[Declaration]:
    """The const/label declarations the properties need (PRISM insists on values for every
    undefined constant in the file, used or not, so unused ones are left out)."""
    decls: dict[str, Declaration] = {}
    for p in properties:
        for d in p.declarations:
            decls.setdefault(f"{d.kind}:{d.name}", d)
    texts = [p.text for p in properties]
    needed: set[str] = set()
    changed = True
    while changed:
        changed = False
        pool = " ".join(texts + [decls[k].value or "" for k in needed])
        words = set(identifiers(pool))
        for key, d in decls.items():
            if key in needed:
                continue
            used = f'"{d.name}"' in pool if d.kind == "label" else d.name in words
            if used:
                needed.add(key)
                changed = True
    return [d for key, d in decls.items() if key in needed]


def distinct(properties: Sequence[NamedProperty]) -> tuple[list[NamedProperty], list[int]]:
    """Each property once (same text, same declarations: the same question) and, per
    property, PRISM's 1-based number of its question in that list. A sweep's files ask some
    questions twice (a requirement's value beside the metric it bounds; the value PRISM
    checks beside a threshold query): PRISM is asked once."""
    first: dict[tuple[str, str], int] = {}
    unique: list[NamedProperty] = []
    numbers: list[int] = []
    for p in properties:
        key = (p.text, repr(p.declarations))
        if key not in first:
            unique.append(p)
            first[key] = len(unique)
        numbers.append(first[key])
    return unique, numbers


def write_property_file(path: Path, properties: Sequence[NamedProperty]) -> None:
    """The properties (with the const/label declarations they use) in PRISM syntax."""
    properties = [inline_formulas(p) for p in properties]
    lines = [d.raw for d in _used_declarations(properties)]
    for p in properties:
        lines.append(f'"{p.name}": {p.text}' if p.named else p.text)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


# --- property text, model type, precision ----------------------------------------------------------


def prism_text(text: str) -> str:
    """The property as PRISM's parser takes it. PRISM has no bound on an optimising operator
    (``Pmax>=0.99 [ F "goal" ]`` is a syntax error for PRISM, valid for Storm); checked in the
    initial state it means ``Pmax=? [ F "goal" ] >= 0.99`` (some scheduler reaches the bound),
    which PRISM evaluates. Everything else is passed through unchanged."""
    q = pctl.classify(text)
    value_text = q.value_text()
    if q.direction is None or value_text is None or q.name is not None:
        return text
    return f"{value_text} {q.comparison} {q.threshold}"


_KEYWORDS = {
    "dtmc": "DTMC",
    "probabilistic": "DTMC",
    "ctmc": "CTMC",
    "stochastic": "CTMC",
    "mdp": "MDP",
    "nondeterministic": "MDP",
    "pomdp": "POMDP",
    "pta": "PTA",
    "popta": "POPTA",
    "ctmdp": "CTMDP",
    "lts": "LTS",
    "ipomdp": "IPOMDP",
    "idtmc": "IDTMC",
    "imdp": "IMDP",
}


def model_type_keyword(model_text: str) -> str | None:
    """The model type its keyword declares (None: no keyword, PRISM then assumes an MDP)."""
    body = re.sub(r"//[^\n]*", "", model_text)
    for word in re.findall(r"\b[a-z]+\b", body):
        if word in _KEYWORDS:
            return _KEYWORDS[word]
        if word == "module":
            return None
    return None


CTMC_EPSILON = 1e-9  # PRISM's Fox-Glynn needs accuracy >= 1e-10 and is given epsilon/8 or so


def precision_args(engine: object, *, model_type: str | None) -> list[str]:
    """Engine and convergence flags. ``-relative`` is PRISM's default criterion, stated so
    that a changed default cannot change the numbers; CTMCs get ``CTMC_EPSILON`` because
    transient analysis at -epsilon 1e-10 fails in PRISM 4.10 ("Overflow in Fox-Glynn")."""
    eps = float(getattr(engine, "epsilon"))
    if model_type == "CTMC":
        eps = max(eps, CTMC_EPSILON)
    return [
        f"-{getattr(engine, 'method')}",
        "-relative",
        "-epsilon",
        repr(eps),
        "-maxiters",
        str(getattr(engine, "max_iters")),
    ]
