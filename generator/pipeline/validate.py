"""Validate a sweep before its first point runs.

A sweep file names robots, strategies, design and task mixes, parameter overrides and
property files; each is checked here, against the sweep's parameter file and against the
model of its first point, so that a typo is one line naming the file, the key and what is
allowed -- before any point is computed, never after the other points ran:

* robots: the parameter file's ``[robots.*]``;
* every override set of the grid (each point's ``[grid.params]`` values) applied to the
  parameter file: unknown keys and out-of-range values (``Params.replace``);
* every property of every property file: it parses (PRISM's property language,
  :mod:`generator.props.prism_lang`), and every label, reward structure and identifier it
  names is the model's (or the property file's). The DTMC of every point is rendered from
  one template, so its first point's model names what all of them have.

Problems with a requirement of the requirements file are not raised: verify reports them
as ERROR verdicts (:func:`property_problems` returns them).
"""

from __future__ import annotations

__all__ = ["BUILTIN_LABELS", "ModelNames", "SWEEP_CONSTANTS", "problem", "property_problems", "validate_sweep"]

import dataclasses
import re
from pathlib import Path
from typing import Any, Iterator, Sequence

from generator.errors import HrcError, PropertyFileError, SweepError
from generator.model.game import build_tables
from generator.model.params import load_params
from generator.paths import ROOT
from generator.pipeline.sweep import SweepSpec, model_text_for, points
from generator.props.files import NamedProperty, expand_property_text, read_properties
from generator.props.prism_lang import Ident, Label, PrismSyntaxError, Query, parse_property

BUILTIN_LABELS = ("init", "deadlock")
SWEEP_CONSTANTS = ("x", "p")  # the sweep sets these on every point


@dataclasses.dataclass(frozen=True)
class ModelNames:
    """What a property may name in a model: from the model text (PRISM's model language)."""

    model: str
    labels: tuple[str, ...]
    rewards: tuple[str, ...]
    identifiers: frozenset[str]  # variables, constants, formulas

    @classmethod
    def of(cls, model: str, text: str) -> "ModelNames":
        body = re.sub(r"//[^\n]*", "", text)
        labels = tuple(re.findall(r'^\s*label\s+"([^"]+)"', body, re.M))
        rewards = tuple(re.findall(r'^\s*rewards\s+"([^"]+)"', body, re.M))
        idents = set(re.findall(r"^\s*([A-Za-z_]\w*)\s*:\s*(?:\[|bool\b|int\b)", body, re.M))
        idents |= set(re.findall(r"\bconst\s+(?:int|double|bool)?\s*([A-Za-z_]\w*)", body))
        idents |= set(re.findall(r"\bformula\s+([A-Za-z_]\w*)", body))
        return cls(model, labels, rewards, frozenset(idents))


def _nodes(node: Any) -> Iterator[Any]:
    yield node
    if dataclasses.is_dataclass(node):
        for f in dataclasses.fields(node):
            child = getattr(node, f.name)
            for c in child if isinstance(child, tuple) else (child,):
                if dataclasses.is_dataclass(c):
                    yield from _nodes(c)


def problem(prop: NamedProperty, names: ModelNames) -> str | None:
    """Why ``prop`` cannot be checked on the model (None: it can), as
    ``file:line[:col]: name: message``."""
    src = Path(prop.source)
    where = f"{src.resolve().relative_to(ROOT) if src.resolve().is_relative_to(ROOT) else src}:{prop.line}"
    text = expand_property_text(prop)
    try:
        tree = parse_property(text)
    except PrismSyntaxError as exc:
        col = f":{prop.column + exc.column}" if text == prop.text else ""
        return f"{where}{col}: {prop.name}: syntax error: {exc}"
    known_labels = ", ".join(f'"{n}"' for n in names.labels) or "none"
    for n in _nodes(tree):
        if isinstance(n, Label) and n.name not in names.labels + BUILTIN_LABELS:
            return (
                f'{where}: {prop.name}: unknown label "{n.name}" (the model {names.model} '
                f'has {known_labels}, plus "init" and "deadlock")'
            )
        if (
            isinstance(n, Query)
            and n.kind == "R"
            and ((isinstance(n.reward, str) and n.reward not in names.rewards) or not names.rewards)
        ):
            return (
                f'{where}: {prop.name}: unknown reward structure "{n.reward}" (the model '
                f"{names.model} has {', '.join(repr(r) for r in names.rewards) or 'none'})"
            )
        if isinstance(n, Ident) and n.name not in names.identifiers | set(SWEEP_CONSTANTS):
            undefined = [d.name for d in prop.undefined_constants()]
            what = (
                "an undefined property constant: give it a value in the property file"
                if n.name in undefined
                else f"not a variable, constant or formula of the model {names.model}"
            )
            return f"{where}: {prop.name}: unknown identifier {n.name!r} ({what})"
    return None


def property_problems(files: Sequence[Path], names: ModelNames) -> list[tuple[Path, str, str]]:
    """(file, property name, message) for every property of ``files`` that cannot be checked;
    a file that cannot be read at all raises (:class:`PropertyFileError`, naming file:line)."""
    out = []
    for f in files:
        for prop in read_properties(path=f):
            msg = problem(prop, names)
            if msg is not None:
                out.append((f, prop.name, msg))
    return out


def validate_sweep(spec: SweepSpec, *, requirements: Path | None = None) -> dict[str, str]:
    """Check ``spec`` before it runs.

    Raises :class:`SweepError` with one line per problem (robots, overrides, properties of
    every property file but ``requirements``); returns {requirement name: message} for the
    properties of ``requirements`` that cannot be checked."""
    src = spec.source
    params = load_params(spec.params_file)
    unknown = [r for r in spec.robots if r not in params.robots]
    if unknown:
        raise SweepError(
            f"{src}: key 'grid.robot': unknown robot {', '.join(map(repr, unknown))}; "
            f"{Path(spec.params_file).name} defines {', '.join(params.robots)}"
        )
    bad_mix = [m for m in spec.design_mixes if not 0 <= m <= 1]
    if bad_mix:
        raise SweepError(f"{src}: key 'grid.design_mix': expected probabilities in [0, 1], got {bad_mix}")
    pts = points(spec)
    for ov in dict.fromkeys(pt.overrides for pt in pts):
        p = params
        for k, v in ov:
            try:
                p = p.replace(k, v)
            except HrcError as exc:
                raise SweepError(f"{src}: key 'grid.params.\"{k}\"' = {v!r}: {exc}") from None
    first = pts[0]
    p = params
    for k, v in first.overrides:
        p = p.replace(k, v)
    path, text = model_text_for(spec, first, build_tables(p, first.robot))
    names = ModelNames.of(path.name, text)
    req = requirements.resolve() if requirements is not None else None
    others = [f for f in spec.property_files if f.resolve() != req]
    try:
        found = property_problems(others, names)
    except PropertyFileError as exc:
        raise SweepError(f"{src}: key 'sweep.properties': {exc}") from None
    if found:
        raise SweepError("\n".join(f"{src}: key 'sweep.properties': {msg}" for _, _, msg in found))
    if req is None:
        return {}
    return {name: msg for _, name, msg in property_problems([req], names)}
