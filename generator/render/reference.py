"""docs/model-reference.md, generated: every variable, constant, formula, label and reward
structure the rendered models declare, with its range (read from the models' own text) and
its meaning and unit (:data:`MEANINGS`, the one place they are written).

The declarations come from the models that ``hrc render`` writes (and the compact and
spells forms the runner renders on demand), so a variable renamed in
``templates/hrc.prism.j2`` without its meaning here fails :func:`render_reference`, and a
committed page that differs from a fresh render is reported by :func:`reference_stale`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from generator.errors import ModelError
from generator.model.game import build_tables
from generator.model.params import Params
from generator.paths import ROOT, TEMPLATES
from generator.render.prism import COMPACT, environment, render_model

__all__ = ["MEANINGS", "REFERENCE", "Declaration", "declarations", "reference_stale", "render_reference"]

REFERENCE = ROOT / "docs" / "model-reference.md"
TEMPLATE = "docs/model-reference.md.j2"

# (kind, name) -> (meaning, unit). Kinds: variable, constant, formula, label, reward.
# A name the models declare and this table lacks (or the reverse) fails the render.
MEANINGS: dict[tuple[str, str], tuple[str, str]] = {
    ("variable", "ph"): (
        "phase of the round: 0 start, 1 act (robot decides, human responds), "
        "2 hidden trust moves, 3 estimate, fatigue and next task update",
        "-",
    ),
    ("variable", "r"): (
        "rounds completed; the full DTMC/MDP/POMDP only (the compact form counts "
        "steps instead: 3 per round after the start step)",
        "rounds",
    ),
    ("variable", "task"): ("the round's task: 0 normal (nrm, probability p), 1 complex (cpx)", "-"),
    ("variable", "ar"): ("the robot's action this round: 0 none yet, 1 execute, 2 quit", "-"),
    ("variable", "ah"): ("the human's response: 0 none yet, 1 check, 2 no check, 3 re-execute (after a quit)", "-"),
    ("variable", "out"): ("outcome of the robot's execution: 0 none, 1 success, 2 failure", "-"),
    ("variable", "trust"): ("the human's trust in the robot (the MDP's robot sees it)", "trust level"),
    ("variable", "fa"): ("fatigue level (levels chain): fatigue value = fa x one level", "fatigue level"),
    ("variable", "est"): (
        "the robot's finite trust estimate, an index on the grid 1, 1+1/r, ..., 7 (DTMC only)",
        "estimate index",
    ),
    ("variable", "fm"): ("spells chain: mode of the current spell, 1 work, 0 rest", "-"),
    ("variable", "fz"): (
        "spells chain: anchor F(t0), the fatigue value at the last work/rest switch, in anchor steps",
        "anchor index",
    ),
    ("variable", "fu"): ("spells chain: rounds since the last switch (held at the saturation cap)", "rounds"),
    ("constant", "x"): (
        "strategy switch of the DTMC: 0 no-trust, 1 single-round, 2 multi-round "
        "(ISTSG); open, bind with --const or a sweep",
        "-",
    ),
    ("constant", "p"): ("task mix P(task = nrm); open, bind with --const or a sweep", "probability"),
    ("constant", "N"): ("rounds of the game (paper: 100)", "rounds"),
    ("constant", "ps_nrm"): ("the robot's success probability on a normal task", "probability"),
    ("constant", "ps_cpx"): ("the robot's success probability on a complex task", "probability"),
    ("formula", "qc_nrm"): (
        "P(human checks | normal task, executed, trust) = S(c_nrm - k*trust)*P0 (eq. 11), a conditional over trust",
        "probability",
    ),
    ("formula", "qc_cpx"): ("the same for a complex task", "probability"),
    ("formula", "qc"): ("the check probability of the round's task", "probability"),
    ("formula", "ps"): ("the robot's success probability on the round's task", "probability"),
    ("formula", "pe_nt"): ("no-trust strategy: P(execute | task, fatigue level)", "probability"),
    ("formula", "pe_sr"): ("single-round strategy: P(execute | task, estimate, fatigue level)", "probability"),
    ("formula", "pe_mr"): ("multi-round (ISTSG) strategy, optimised for the file's design mix", "probability"),
    ("formula", "pe"): ("P(execute) of the strategy x selects", "probability"),
    ("formula", "works"): ("the human works this round (checks or re-executes); otherwise rests", "Boolean"),
    ("formula", "fval"): ("spells chain: fatigue value, eq. 8 (work) / eq. 9 (rest) at the spell", "fatigue (levels)"),
    ("formula", "fa"): ("spells chain: the fatigue level the robot reads, nearest level of fval", "fatigue level"),
    ("formula", "capw"): ("spells chain: cap of fu in a work spell (curve within saturation of its limit)", "rounds"),
    ("formula", "capr"): ("spells chain: cap of fu in a rest spell", "rounds"),
    ("label", "end"): (
        "the game is over (r = N); not in the compact form, which asks step bounds instead (F[K,K] with K = 1 + 3N)",
        "-",
    ),
    ("reward", "time"): (
        "efficiency: Table 1's time reward per round with the fatigue penalty "
        'R_t0*lambda*F on human work (eq. 7); R{"time"}=? [ F "end" ] is the '
        "paper's efficiency",
        "reward units per run",
    ),
    ("reward", "c_rate"): (
        'accuracy: 1/N per correct round (Table 2), so R{"c_rate"}=? [ F "end" ] is the correct-round rate',
        "fraction of rounds",
    ),
    ("reward", "trust"): ("mean trust over the run (trust after each round's update, /N)", "trust level"),
    ("reward", "fatigue"): ("mean fatigue level over the run (/N)", "fatigue level"),
    ("reward", "trust_end"): (
        "final trust (collected once: last round in the full form, I=K in the compact form)",
        "trust level",
    ),
    ("reward", "fatigue_end"): ("expected final fatigue level (collected once, as trust_end)", "fatigue level"),
    ("reward", "checks"): ("number of checks by the human", "checks"),
    ("reward", "rexec"): ("number of re-executions by the human (after a robot's quit)", "re-executions"),
    ("reward", "errors"): ("unchecked failures: wrong picks that slip through", "errors"),
}

_VAR = re.compile(r"^\s*(\w+)\s*:\s*\[(.+?)\.\.(.+?)\]\s*init\s+(\S+?)\s*;", re.M)
_CONST = re.compile(r"^\s*const\s+(int|double|bool)\s+(\w+)\s*(?:=\s*([^;]+?))?\s*;", re.M)
_FORMULA = re.compile(r"^\s*formula\s+(\w+)\s*=", re.M)
_LABEL = re.compile(r'^\s*label\s+"(\w+)"\s*=\s*([^;]+?)\s*;', re.M)
_REWARD = re.compile(r'^\s*rewards\s+"(\w+)"', re.M)
_OBSERVABLES = re.compile(r"^\s*observables\s+(.*?)\s*endobservables", re.M | re.S)


@dataclass(frozen=True)
class Declaration:
    kind: str  # variable | constant | formula | label | reward
    name: str
    detail: str  # a variable's range and initial value, a constant's type and value, a label's definition


def declarations(text: str) -> list[Declaration]:
    """What one rendered model declares, in the order of its text."""
    consts = {m.group(2): m.group(3) for m in _CONST.finditer(text)}

    def resolve(bound: str) -> str:
        value = consts.get(bound.strip())
        return f"{bound.strip()} = {value}" if value is not None else bound.strip()

    found: list[tuple[int, Declaration]] = []
    for m in _CONST.finditer(text):
        value = m.group(3) if m.group(3) is not None else "open"
        found.append((m.start(), Declaration("constant", m.group(2), f"{m.group(1)}, {value}")))
    for m in _FORMULA.finditer(text):
        found.append((m.start(), Declaration("formula", m.group(1), "formula")))
    for m in _VAR.finditer(text):
        found.append(
            (
                m.start(),
                Declaration(
                    "variable", m.group(1), f"{resolve(m.group(2))} .. {resolve(m.group(3))}, init {m.group(4)}"
                ),
            )
        )
    for m in _LABEL.finditer(text):
        found.append((m.start(), Declaration("label", m.group(1), m.group(2))))
    for m in _REWARD.finditer(text):
        found.append((m.start(), Declaration("reward", m.group(1), "reward structure")))
    return [d for _, d in sorted(found, key=lambda item: item[0])]


def _observables(text: str) -> set[str]:
    m = _OBSERVABLES.search(text)
    return {name.strip() for name in m.group(1).split(",")} if m else set()


@dataclass(frozen=True)
class _Row:
    kind: str
    name: str
    detail: str
    forms: str
    meaning: str
    unit: str


@dataclass(frozen=True)
class _Model:
    form: str  # dtmc | compact | mdp | pomdp
    chain: str  # levels | spells
    robot: str
    text: str


def _models(params: Params, templates: Path) -> list[_Model]:
    """Every model form the toolkit renders, for every robot, with the paper's fatigue chain,
    and one robot's forms with the spells chain."""
    mix = params.design_task_mixes[0]
    out = []
    for chain, p, robots in (
        ("levels", params, list(params.robots)),
        ("spells", params.replace("fatigue.model", "spells"), list(params.robots)[:1]),
    ):
        for robot in robots:
            tables = build_tables(p, robot)
            for form in ("dtmc", COMPACT, "mdp", "pomdp"):
                model = render_model(tables, form, mix if form in ("dtmc", COMPACT) else None, templates=templates)
                out.append(_Model("compact" if form == COMPACT else form, chain, robot, model.text))
    return out


def _forms(seen: Sequence[tuple[str, str]]) -> str:
    forms = list(dict.fromkeys(form for form, _ in seen))
    chains = {chain for _, chain in seen}
    return ", ".join(forms) + ("" if len(chains) > 1 else f" ({next(iter(chains))} chain only)")


def _detail(seen: Sequence[tuple[str, str]]) -> str:
    """One detail, or each with the robots it holds for."""
    details = list(dict.fromkeys(d for d, _ in seen))
    if len(details) == 1:
        return details[0]
    return "; ".join(f"{d} ({', '.join(dict.fromkeys(r for dd, r in seen if dd == d))})" for d in details)


def _rows(models: Sequence[_Model]) -> list[_Row]:
    order: list[tuple[str, str]] = []
    details: dict[tuple[str, str], list[tuple[str, str]]] = {}
    forms: dict[tuple[str, str], list[tuple[str, str]]] = {}
    observed: set[str] = set()
    for m in models:
        if m.form == "pomdp":
            observed |= _observables(m.text)
        for d in declarations(m.text):
            key = (d.kind, d.name)
            if key not in details:
                order.append(key)
                details[key], forms[key] = [], []
            details[key].append((d.detail, m.robot))
            forms[key].append((m.form, m.chain))
    missing = [f"{k} {n}" for k, n in order if (k, n) not in MEANINGS]
    unused = [f"{k} {n}" for k, n in MEANINGS if (k, n) not in details]
    if missing or unused:
        raise ModelError(
            "generator/render/reference.py MEANINGS does not match the rendered models: "
            + "; ".join(
                filter(
                    None,
                    [
                        f"declared without a meaning: {', '.join(missing)}" if missing else "",
                        f"meaning of nothing declared: {', '.join(unused)}" if unused else "",
                    ],
                )
            )
        )
    rows = []
    for key in order:
        meaning, unit = MEANINGS[key]
        if key[0] == "variable" and any(form == "pomdp" for form, _ in forms[key]):
            meaning += "; observed by the POMDP's robot" if key[1] in observed else "; hidden in the POMDP"
        rows.append(_Row(key[0], key[1], _detail(details[key]), _forms(forms[key]), meaning, unit))
    return rows


def render_reference(params: Params, templates: Path = TEMPLATES) -> str:
    """The text of docs/model-reference.md for ``params`` (raises ModelError when a declared
    name has no meaning in :data:`MEANINGS`, or a meaning names nothing declared)."""
    rows = _rows(_models(params, templates))
    kinds = [
        ("variable", "Variables"),
        ("constant", "Constants"),
        ("formula", "Formulas"),
        ("label", "Labels"),
        ("reward", "Reward structures"),
    ]
    sections = [(title, [r for r in rows if r.kind == kind]) for kind, title in kinds]
    return (
        environment(templates).get_template(TEMPLATE).render(sections=sections, params_source=Path(params.source).name)
    )


def reference_stale(text: str, path: Path = REFERENCE) -> str | None:
    """Why the committed page differs from ``text`` (None when it is fresh)."""
    if not path.exists():
        return f"{path}: missing (run `make docs`)"
    old = path.read_text()
    if old == text:
        return None
    first = f"{len(old.splitlines())} lines -> {len(text.splitlines())} lines"
    for i, (a, b) in enumerate(zip(old.splitlines(), text.splitlines())):
        if a != b:
            col = next((c for c, (x, y) in enumerate(zip(a, b)) if x != y), min(len(a), len(b)))
            first = f"line {i + 1}: {a[max(0, col - 20) : col + 40]!r} -> {b[max(0, col - 20) : col + 40]!r}"
            break
    return f"{path}: differs from a fresh render ({first}); run `make docs` and commit"
