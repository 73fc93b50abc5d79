"""Render the PRISM models (DTMC, MDP, POMDP) from templates/hrc.prism.j2.

File parameters (rendered into the text, so changing them means re-rendering): the
rounds N, every probability table (trust, human, estimator, fatigue), the strategy
tables and the robot. Open parameters (PRISM `const` left undefined, bound at check
time): the task mix `p` (only used in probabilities, so one file serves a whole sweep
and stormpy's parametric engine can treat it as a symbol) and, in the DTMC, the
strategy switch `x` (0 no-trust, 1 single-round, 2 multi-round, as in the paper).
The multi-round table depends on the task mix it was optimised for, so each DTMC file
is rendered for one *design* mix (its name says which); evaluating it at another p is
the robustness question.
"""

from __future__ import annotations

__all__ = [
    "COMPACT",
    "FORMS",
    "INSTANT_REWARDS",
    "MODELS",
    "ROUND_VAR",
    "RenderedModel",
    "STEPS_PER_ROUND",
    "context",
    "environment",
    "horizon_steps",
    "model_filename",
    "render_all",
    "render_model",
    "stale",
    "write",
]

import difflib
import functools
import hashlib
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any, Sequence

import jinja2

from generator.errors import ModelError
from generator.model.game import GameTables, build_tables
from generator.model.params import SCENARIO_KINDS, TASKS, TRUST_LEVELS, Params
from generator.model.quantise import fmt
from generator.model.strategies import StrategyTable, multi_round, no_trust, single_round

from generator.paths import MODELS, TEMPLATES  # noqa: E402  (re-exported)

FORMS = ("dtmc", "mdp", "pomdp")  # committed in models/
COMPACT = "dtmc_compact"  # rendered on demand by the sweep runner
_EXT = {"dtmc": "pm", "mdp": "nm", "pomdp": "pomdp", COMPACT: "compact.pm"}
STEPS_PER_ROUND = 3  # ph=1 act, ph=2 trust, ph=3 update
ROUND_VAR = "r"  # the full forms' round counter (not in the compact form)
# rewards collected once, at the end of the game (the last round's ph=3 in the full forms, a
# state reward asked with I=K in the compact form)
INSTANT_REWARDS = frozenset({"trust_end", "fatigue_end"})


def horizon_steps(rounds: int) -> int:
    """The step at which the full DTMC reaches "end": the start step + 3 per round."""
    return 1 + STEPS_PER_ROUND * rounds


_TITLE = {
    "dtmc": "DTMC with the three robot strategies embedded (x selects)",
    "mdp": "MDP: robot choice nondeterministic, trust observed (full-information upper bound)",
    "pomdp": "POMDP: robot choice nondeterministic, trust hidden (observation-based robot)",
    COMPACT: "compact DTMC without round counter (the runner's fast form of the DTMC)",
}
_SCEN_GUARD = {"unchecked": "ah=2", "check_success": "ah=1 & out=1", "check_failure": "ah=1 & out=2", "quit": "ah=3"}


@dataclass(frozen=True)
class RenderedModel:
    form: str
    robot: str
    design_mix: float | None
    path: Path
    text: str

    @property
    def sha256(self) -> str:
        return hashlib.sha256(self.text.encode()).hexdigest()


def model_filename(form: str, robot: str, design_mix: float | None = None) -> str:
    if form in ("dtmc", COMPACT):
        return f"hrc_{robot}_p{design_mix:g}.{_EXT[form]}"
    return f"hrc_{robot}.{_EXT[form]}"


@functools.lru_cache(maxsize=8)
def environment(templates: Path = TEMPLATES) -> jinja2.Environment:
    """The one Jinja environment of generated text (StrictUndefined) over ``templates``; one
    per process and folder: it caches the compiled template (the compile costs more than a
    render)."""
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(templates)),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )


def _dist(var: str, row: dict[int, Fraction] | Sequence[Fraction], offset: int = 0) -> str:
    items = row.items() if isinstance(row, dict) else enumerate(row)
    parts = [(k + offset, v) for k, v in items if v != 0]
    if sum(v for _, v in parts) != 1:
        raise ModelError(f"row for {var} does not sum to 1: {parts}")
    if len(parts) == 1:
        return f"({var}'={parts[0][0]})"
    return " + ".join(f"{fmt(v)} : ({var}'={k})" for k, v in parts)


def _cond(var: str, values: Sequence[str], levels: Sequence[int] | None = None) -> str:
    """Nested conditional (var<=l0 ? v0 : (var<=l1 ? v1 : ...)) over the levels of `var`
    (0, 1, 2, ... unless given), merging runs of equal values."""
    runs: list[tuple[int, str]] = []  # (last level of run, value)
    for lv, v in zip(levels if levels is not None else range(len(values)), values):
        if runs and runs[-1][1] == v:
            runs[-1] = (lv, v)
        else:
            runs.append((lv, v))
    expr = runs[-1][1]
    for last, v in reversed(runs[:-1]):
        expr = f"({var}<={last} ? {v} : {expr})"
    return expr


def _strategy_expr(table: StrategyTable) -> str:
    per_task = []
    for ti in range(len(TASKS)):
        per_est = [
            _cond("fa", [fmt(Fraction(int(k), table.denominator)) for k in table.numerators[ti, e]])
            for e in range(table.numerators.shape[1])
        ]
        per_task.append(_cond("est", per_est))
    return _cond("task", per_task)


_FIXED: dict[tuple[int, str], tuple[GameTables, dict[str, Any]]] = {}


def context(tables: GameTables, form: str, design_mix: float | None) -> dict[str, Any]:
    """The template's values: those of the tables and form (computed once per tables object,
    which a sweep shares across a robot's design mixes) and the design mix's strategy."""
    key = (id(tables), form)
    hit = _FIXED.get(key)
    if hit is None or hit[0] is not tables:
        if len(_FIXED) > 8:
            _FIXED.clear()
        hit = _FIXED[key] = (tables, _fixed_context(tables, form))
    ctx = {**hit[1], "design_mix": design_mix}
    fixed_pe = ctx.pop("pe_fixed")
    if ctx["dtmc"]:
        if design_mix is None:
            raise ModelError(f"{form} form needs the design task mix of its ISTSG table")
        ctx["pe"] = {**fixed_pe, "mr": _strategy_expr(multi_round(tables, design_mix))}
    return ctx


def _fixed_context(tables: GameTables, form: str) -> dict[str, Any]:
    p: Params = tables.params
    f = p.fatigue
    fat_unit = Fraction(repr(f.F_max)) / f.levels
    dtmc = form in ("dtmc", COMPACT)
    ctx: dict[str, Any] = {
        "form": form,
        "form_title": _TITLE[form],
        "dtmc": dtmc,
        "compact": form == COMPACT,
        "model_type": "dtmc" if dtmc else form,
        "rguard": "" if form == COMPACT else " & r<N",
        "horizon": horizon_steps(p.rounds),
        "params_source": Path(p.source).name,
        "params_digest": p.digest(),
        "robot": tables.robot,
        "rounds": p.rounds,
        "n_fat": tables.n_fat,
        "n_est": tables.n_est,
        "fat_unit": fmt(fat_unit),
        "ps": {t: fmt(v) for t, v in tables.p_success.items()},
        "trust_init": 1,
        "est_init": tables.initial_estimate,
        "fa_init": f.initial_level,
        "b0": _dist("trust", tables.b0, offset=1),
        "grid_step": fmt(Fraction(1, round(1 / p.strategy.grid_step))),
        "est_values": ", ".join(f"{e}->{fmt(Fraction(repr(float(m))))}" for e, m in enumerate(tables.grid)),
    }
    # trust values are 1..7, so conditionals compare with the levels themselves
    ctx["qc"] = {t: _cond("trust", [fmt(v) for v in tables.check_true[t]], TRUST_LEVELS) for t in TASKS}
    scen = []
    for ti, task in enumerate(TASKS):
        for kind in SCENARIO_KINDS:
            name = f"{task}_{kind}"
            s = p.trust.scenarios[name]
            matrix = tables.trust[name]
            branches = [
                f"{_cond('trust', [fmt(row[k]) for row in matrix], TRUST_LEVELS)} : (trust'={k + 1})"
                for k in range(len(TRUST_LEVELS))
                if any(row[k] for row in matrix)
            ]
            scen.append(
                {
                    "name": name,
                    "alpha": s.alpha,
                    "beta": s.beta,
                    "sigma": s.sigma,
                    "source": s.source,
                    "guard": f"task={ti} & {_SCEN_GUARD[kind]}",
                    "branches": branches,
                }
            )
    ctx["scenarios"] = scen
    ctx["estimator"] = [
        {
            "name": f"{task}_{kind}",
            "guard": f"task={ti} & {_SCEN_GUARD[kind]}",
            **_split_exprs("est", tables.estimator[(task, kind)]),
        }
        for ti, task in enumerate(TASKS)
        for kind in SCENARIO_KINDS
    ]
    ctx["spells"] = f.model == "spells"
    if ctx["spells"]:
        ctx.update(_spell_context(tables))
        fat_var = "fval"  # fatigue value in fatigue units
        coef = Fraction(repr(f.lam))
    else:
        ctx["fatigue"] = [
            {"name": mode, "guard": "works" if mode == "work" else "!works", **_split_exprs("fa", tables.fatigue[mode])}
            for mode in ("work", "rest")
        ]
        fat_var = "fa"
        coef = Fraction(repr(f.lam)) * fat_unit
    # fatigue in levels for the "fatigue"/"fatigue_end" rewards (fa itself for the level chain)
    ctx["to_level"] = "" if fat_unit == 1 else f"/{fmt(fat_unit)}"
    ctx["flev"] = "fa" if not ctx["spells"] else f"fval{ctx['to_level']}"
    lines = []
    for ti, task in enumerate(TASKS):
        r0 = p.time_rewards[task]
        for ah, base, works in ((1, r0.exec_check, True), (2, r0.exec_quit, False), (3, r0.quit_rexec, True)):
            b = Fraction(repr(float(base)))
            expr = f"{fmt(b)} - {fmt(b * coef)}*{fat_var}" if works and coef else fmt(b)
            lines.append(f"ph=3 & task={ti} & ah={ah} : {expr};")
    ctx["time_rewards"] = lines
    acc = p.accuracy_rewards
    ctx["accuracy_rewards"] = [
        f"{guard} : {fmt(Fraction(repr(float(credit))))}/N;"
        for guard, credit in (
            ("ph=3 & ah=1", acc.exec_check),
            ("ph=3 & ah=3", acc.quit_rexec),
            ("ph=3 & ah=2 & out=1", acc.exec_quit_success),
            ("ph=3 & ah=2 & out=2", acc.exec_quit_failure),
        )
        if credit
    ]
    ctx["pe_fixed"] = (
        {"nt": _strategy_expr(no_trust(tables)), "sr": _strategy_expr(single_round(tables))} if dtmc else {}
    )
    return ctx


def _spell_context(tables: GameTables) -> dict[str, Any]:
    """PRISM text for the spell representation: variables fm (1 work, 0 rest), fz (anchor
    F(t0) = fz*d), fu (rounds since the switch); formulas fval (eq. 8 / 9 on the grid) and
    fa (the level the robot reads); one switch command per (mode, anchor)."""
    ch = tables.fatigue_chain
    f = tables.params.fatigue
    d_tab, g_tab = ch.curves
    n_anchor = len(ch.caps[0])
    index = {s: i for i, s in enumerate(ch.spells)}
    step = ch.anchor_step
    u_max = max(max(ch.caps[0]), max(ch.caps[1]))
    d_expr = _cond("fu", [fmt(v) for v in d_tab[: u_max + 1]])
    g_expr = _cond("fu", [fmt(v) for v in g_tab[: u_max + 1]])
    a = "fz" if step == 1 else f"fz*{fmt(step)}"
    fmax = fmt(Fraction(repr(f.F_max)))
    fval = f"(fm=1 ? {a} + ({fmax} - {a})*{g_expr} : {a}*{d_expr})"

    def per_anchor(m: int, values: Sequence[str]) -> str:
        """A conditional over fz of per-anchor conditionals over fu (values per state)."""
        per_z = []
        for z in range(n_anchor):
            us = range(ch.caps[m][z] + 1)
            per_z.append(_cond("fu", [values[index[(m, z, u)]] for u in us]))
        return _cond("fz", per_z)

    levels = [str(v) for v in ch.level]
    fa = f"(fm=1 ? {per_anchor(1, levels)} : {per_anchor(0, levels)})"
    switches = []
    for m, guard in ((0, "works"), (1, "!works")):
        rows = ch.work if m == 0 else ch.rest
        for z in range(n_anchor):
            lo, hi, w = [], [], []
            for u in range(ch.caps[m][z] + 1):
                row = rows[index[(m, z, u)]]
                keys = sorted(row)
                zs = [ch.spells[k][1] for k in keys]
                if len(keys) == 1:
                    zs, keys = zs * 2, keys * 2
                lo.append(str(zs[0]))
                hi.append(str(zs[1]))
                w.append(fmt(row[keys[1]]) if keys[1] != keys[0] else "0")
            switches.append(
                {
                    "guard": f"{guard} & fm={m} & fz={z}",
                    "to": 1 - m,
                    "lo": _cond("fu", lo),
                    "hi": _cond("fu", hi),
                    "w": _cond("fu", w),
                    "name": f"{'rest' if m == 0 else 'work'} -> "
                    f"{'work' if m == 0 else 'rest'} from anchor {fmt(step * z)}",
                }
            )
    # expected fatigue value after this round's update, per state (full DTMC fatigue_end)
    nxt = {}
    for mode, rows in (("work", ch.work), ("rest", ch.rest)):
        vals = [fmt(sum(pr * ch.value[j] for j, pr in row.items())) for row in rows]
        nxt[mode] = f"(fm=1 ? {per_anchor(1, vals)} : {per_anchor(0, vals)})"
    return {
        "spell_fval": fval,
        "spell_fa": fa,
        "spell_switches": switches,
        "spell_capw": _cond("fz", [str(c) for c in ch.caps[1]]),
        "spell_capr": _cond("fz", [str(c) for c in ch.caps[0]]),
        "spell_next": nxt,
        "n_anchor": n_anchor,
        "u_max": u_max,
        "anchor_step": fmt(step),
        "spell_states": ch.n,
        "saturation": f.saturation,
        "fz_init": ch.spells[ch.initial][1],
    }


def _split_exprs(var: str, rows: Sequence[dict[int, Fraction]]) -> dict[str, str]:
    """A table of two-point rows as three conditionals over `var`: lower target, upper
    target and the weight of the upper one (so one command replaces one per row)."""
    lo, hi, w = [], [], []
    for i, row in enumerate(rows):
        keys = sorted(k for k, v in row.items() if v)
        if len(keys) == 1:
            keys = keys * 2
        if len(keys) != 2 or sum(row.values()) != 1:
            raise ModelError(f"{var} table row {i} is not a two-point distribution: {row}")
        lo.append(str(keys[0]))
        hi.append(str(keys[1]))
        w.append(fmt(row[keys[1]]) if keys[1] != keys[0] else "0")
    return {"lo": _cond(var, lo), "hi": _cond(var, hi), "w": _cond(var, w)}


def render_model(
    tables: GameTables, form: str, design_mix: float | None = None, out_dir: Path = MODELS, templates: Path = TEMPLATES
) -> RenderedModel:
    if form not in FORMS + (COMPACT,):
        raise ModelError(f"unknown model form '{form}'; expected one of {FORMS + (COMPACT,)}")
    text = environment(templates).get_template("hrc.prism.j2").render(**context(tables, form, design_mix))
    if "{{" in text or "{%" in text:
        raise ModelError("template left Jinja syntax in the output")
    path = out_dir / model_filename(form, tables.robot.name, design_mix)
    return RenderedModel(form, tables.robot.name, design_mix if form in ("dtmc", COMPACT) else None, path, text)


def render_all(
    params: Params, out_dir: Path = MODELS, robots: Sequence[str] | None = None, mixes: Sequence[float] | None = None
) -> list[RenderedModel]:
    out = []
    for robot in robots or list(params.robots):
        tables = build_tables(params, robot)
        for mix in mixes or params.design_task_mixes:
            out.append(render_model(tables, "dtmc", mix, out_dir))
        out.append(render_model(tables, "mdp", None, out_dir))
        out.append(render_model(tables, "pomdp", None, out_dir))
    return out


def write(models: Sequence[RenderedModel]) -> list[Path]:
    written = []
    for m in models:
        m.path.parent.mkdir(parents=True, exist_ok=True)
        if not m.path.exists() or m.path.read_text() != m.text:
            m.path.write_text(m.text)
        written.append(m.path)
    return written


def stale(models: Sequence[RenderedModel]) -> list[str]:
    """Descriptions of committed files that differ from a fresh render (empty = fresh)."""
    problems = []
    for m in models:
        if not m.path.exists():
            problems.append(f"{m.path}: missing (run `make models`)")
            continue
        old = m.path.read_text()
        if old != m.text:
            diff = next(
                (
                    l
                    for l in difflib.unified_diff(old.splitlines(), m.text.splitlines(), lineterm="", n=0)
                    if l.startswith(("-", "+")) and not l.startswith(("---", "+++"))
                ),
                "",
            )
            problems.append(f"{m.path}: differs from a fresh render (first change: {diff[:120]})")
    expected = {m.path.name for m in models}
    out_dir = models[0].path.parent if models else MODELS
    for extra in sorted(out_dir.glob("hrc_*")):
        if extra.name not in expected:
            problems.append(f"{extra}: not produced by the templates (remove it)")
    return problems
