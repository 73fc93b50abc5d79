"""The spell representation in the rendered models: the compact form answers the
translated properties with exactly the full DTMC's numbers (exact arithmetic), the
simulator on the same chain covers the model checker, and PRISM parses the files and
agrees with stormpy (skipped without PRISM)."""

from __future__ import annotations

import subprocess
from fractions import Fraction
from pathlib import Path

import pytest

stormpy = pytest.importorskip("stormpy")

from generator.engines.compact import translate  # noqa: E402
from generator.engines.prism import PrismEngine  # noqa: E402
from generator.engines.storm import StormEngine  # noqa: E402
from generator.model.evaluate import evaluate  # noqa: E402
from generator.model.game import build_tables  # noqa: E402
from generator.model.simulate import simulate  # noqa: E402
from generator.model.strategies import strategy  # noqa: E402
from generator.props.files import NamedProperty  # noqa: E402
from generator.render.prism import COMPACT, FORMS, horizon_steps, render_model  # noqa: E402

stormpy.developer.set_log_level(stormpy.developer.LogLevel.OFF)

QUERIES = [
    'R{"time"}=? [ F "end" ]',
    'R{"c_rate"}=? [ F "end" ]',
    'R{"trust"}=? [ F "end" ]',
    'R{"fatigue"}=? [ F "end" ]',
    'R{"trust_end"}=? [ F "end" ]',
    'R{"fatigue_end"}=? [ F "end" ]',
    'R{"checks"}=? [ F "end" ]',
    'P=? [ F "end" & fa=0 ]',
    'P=? [ F "end" & fa=1 ]',
    'P=? [ F "end" & fa=2 ]',
    'P=? [ F "end" & trust=7 ]',
    'P=? [ F "end" & fm=1 & fu>=2 ]',
]


def small_spells(params, rounds: int):
    """A fast-saturating curve on 2 levels: every spell feature, few states."""
    p = params
    for key, val in (
        ("fatigue.model", "spells"),
        ("fatigue.levels", 2),
        ("fatigue.F_max", 2.0),
        ("fatigue.t_half", 2.0),
        ("fatigue.k_work", 1.2),
        ("fatigue.k_rest", 0.9),
        ("fatigue.saturation", 0.25),
        ("fatigue.lambda", 0.1),
        ("game.rounds", rounds),
    ):
        p = p.replace(key, val)
    return p


def _exact_values(path: Path, consts: dict, texts: list[str]) -> list[Fraction]:
    prog = stormpy.parse_prism_program(str(path))
    prog, _ = stormpy.instantiate_constants(prog, consts)
    props = stormpy.parse_properties(";\n".join(texts), prog)
    model = stormpy.build_model[stormpy.Rational](prog, props)
    init = model.initial_states[0]
    return [Fraction(str(stormpy.model_checking(model, p, only_initial_states=True).get_value(init))) for p in props]


def test_compact_spells_equal_the_full_dtmc_exactly(params, tmp_path):
    p = small_spells(params, 2)
    tables = build_tables(p, "high")
    assert 10 < tables.fatigue_chain.n < 40
    full = render_model(tables, "dtmc", 0.5, tmp_path)
    comp = render_model(tables, COMPACT, 0.5, tmp_path)
    for m in (full, comp):
        m.path.write_text(m.text)
    k = horizon_steps(2)
    ctexts = [translate(t, k, full.text) for t in QUERIES]
    assert all(ctexts)
    for x in (0, 1, 2):
        a = _exact_values(full.path, {"x": x, "p": 0.3}, QUERIES)
        b = _exact_values(comp.path, {"x": x, "p": 0.3}, ctexts)
        assert a == b
        assert sum(a[7:10]) == 1  # the levels the robot reads cover all mass


def test_simulated_spell_chain_covers_the_model(params):
    p = params.replace("fatigue.model", "spells").replace("game.rounds", 30)
    tables = build_tables(p, "high")
    table = strategy(tables, "no-trust", 0.3)
    ev = evaluate(tables, table, task_mix=0.3)
    sim = simulate(tables, table, task_mix=0.3, paths=4000, seed=5, belief="finite", fatigue="spells")
    for k in ("efficiency", "fatigue_end", "fatigue_mean", "trust_end"):
        assert sim.estimates[k].covers(ev.values[k]), k


PRISM = PrismEngine()


@pytest.mark.skipif(not PRISM.available(), reason="PRISM not installed (set PRISM=...)")
def test_prism_parses_every_spell_form_and_agrees_with_stormpy(params, tmp_path):
    p = small_spells(params, 3)
    tables = build_tables(p, "high")
    props = [NamedProperty(name=f"q{i}", text=t, line=i + 1) for i, t in enumerate(QUERIES)]
    for form in FORMS:
        m = render_model(tables, form, 0.5 if form == "dtmc" else None, tmp_path)
        m.path.write_text(m.text)
        if form != "dtmc":
            # the MDP and POMDP forms: PRISM parses and builds them (no property: solving a
            # POMDP in PRISM takes minutes even here)
            out = subprocess.run(
                [PRISM._resolve(), str(m.path), "-const", "p=0.5"], capture_output=True, text=True, timeout=300
            )
            assert out.returncode == 0 and "Error" not in out.stdout, out.stdout[-2000:]
            assert "States:" in out.stdout
            continue
        for x in (2,):
            pr = PRISM.check(model=m.path, properties=props, constants={"x": x, "p": 0.5})
            st = StormEngine().check(model=m.path, properties=props, constants={"x": x, "p": 0.5})
            for q in props:
                assert pr.result(q.name).value == pytest.approx(st.result(q.name).value, rel=1e-6, abs=1e-8), q.text
