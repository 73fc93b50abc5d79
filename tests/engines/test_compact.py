"""The compact DTMC (no round counter) answers the translated properties with exactly
the full DTMC's numbers: exact arithmetic on small horizons for every property of the
library, float at N = 100, and the structural invariant the translation relies on."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import pytest

stormpy = pytest.importorskip("stormpy")

from generator.engines.compact import translate  # noqa: E402
from generator.model.game import build_tables  # noqa: E402
from generator.props.files import read_properties  # noqa: E402
from generator.render.prism import COMPACT, MODELS, horizon_steps, render_model  # noqa: E402
from generator.pipeline.sweep import value_properties  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
stormpy.developer.set_log_level(stormpy.developer.LogLevel.OFF)


def _values(path: Path, consts: dict, texts: list[str], *, exact: bool) -> list:
    prog = stormpy.parse_prism_program(str(path))
    prog, _ = stormpy.instantiate_constants(prog, consts)
    props = stormpy.parse_properties(";\n".join(texts), prog)
    model = (stormpy.build_model[stormpy.Rational](prog, props) if exact
             else stormpy.build_model(prog, props))
    init = model.initial_states[0]
    out = []
    for p in props:
        res = stormpy.model_checking(model, p, only_initial_states=True)
        if res.is_qualitative():
            out.append(bool(res[init]))
            continue
        v = res.get_value(init)
        out.append(Fraction(str(v)) if exact else v)
    return out


def _library():
    props = [p for f in sorted((ROOT / "properties").glob("*.props")) for p in read_properties(path=f)]
    return props + value_properties(props)


@pytest.fixture(scope="module")
def small(params, tmp_path_factory):
    d = tmp_path_factory.mktemp("compact")
    p = params.replace("game.rounds", 2)
    tables = build_tables(p, "high")
    full = render_model(tables, "dtmc", 0.5, d)
    comp = render_model(tables, COMPACT, 0.5, d)
    for m in (full, comp):
        m.path.write_text(m.text)
    return full, comp, horizon_steps(2)


def test_every_library_property_translates(small):
    full, _, k = small
    untranslated = [p.name for p in _library() if translate(p.text, k, full.text) is None]
    assert untranslated == []


@pytest.mark.parametrize("x", [0, 1, 2])
def test_compact_equals_full_exactly(small, x):
    full, comp, k = small
    props = _library()
    texts = [p.text for p in props]
    ctexts = [translate(t, k, full.text) for t in texts]
    for p_mix in ("0.5", "0.3"):
        consts = {"x": x, "p": stormpy.Rational(p_mix)}
        a = _values(full.path, consts, texts, exact=True)
        b = _values(comp.path, consts, ctexts, exact=True)
        for prop, va, vb in zip(props, a, b):
            assert va == vb, (prop.name, p_mix, va, vb)


def test_every_path_reaches_end_at_exactly_step_k(small):
    full, _, k = small
    before, at = _values(full.path, {"x": 2, "p": stormpy.Rational("1/2")},
                         [f'P=? [ F<{k} "end" ]', f'P=? [ F<={k} "end" ]'], exact=True)
    assert before == 0 and at == 1
    assert k == 1 + 3 * 2


def test_translation_rules():
    k = 301
    model = ('rewards "a"\n  ph=3 : 1;\nendrewards\nrewards "b"\n  ph=3 & r=2 : 1;\nendrewards\n'
             'rewards "trust_end"\n  ph=3 & r=N-1 : trust;\nendrewards\n')
    assert translate('R{"a"}=? [ F "end" ]', k, model) == 'R{"a"}=? [ C<=301 ]'
    assert translate('R{"a"}>=0.9 [ F "end" ]', k, model) == 'R{"a"}>=0.9 [ C<=301 ]'
    assert translate('R{"b"}=? [ F "end" ]', k, model) is None           # uses the counter
    assert translate('R{"trust_end"}=? [ F "end" ]', k, model) == 'R{"trust_end"}=? [ I=301 ]'
    assert translate('R{"nope"}=? [ F "end" ]', k, model) is None
    assert translate('P=? [ F "end" & trust=3 ]', k, model) == "P=? [ F[301,301] trust=3 ]"
    assert translate('P>=0.8 [ F "end" & trust>=4 ]', k, model) == "P>=0.8 [ F[301,301] trust>=4 ]"
    assert translate('P=? [ F "end" ]', k, model) == "P=? [ F[301,301] true ]"
    assert translate('P=? [ F "end" & r=1 ]', k, model) is None
    assert translate('P=? [ F "end" & "fail" ]', k, model) is None
    assert translate('P=? [ F trust=1 ]', k, model) is None
    assert translate('P=? [ G trust>=2 ]', k, model) is None


@pytest.mark.slow
def test_compact_equals_full_at_100_rounds(params, tmp_path):
    full_path = MODELS / "hrc_high_p0.5.pm"
    full_text = full_path.read_text()
    comp = render_model(build_tables(params, "high"), COMPACT, 0.5, tmp_path)
    comp.path.write_text(comp.text)
    k = horizon_steps(params.rounds)
    texts = ['R{"time"}=? [ F "end" ]', 'R{"trust_end"}=? [ F "end" ]',
             'R{"fatigue_end"}=? [ F "end" ]', 'P=? [ F "end" & trust=7 ]']
    a = _values(full_path, {"x": 2, "p": 0.5}, texts, exact=False)
    b = _values(comp.path, {"x": 2, "p": 0.5}, [translate(t, k, full_text) for t in texts],
                exact=False)
    for t, va, vb in zip(texts, a, b):
        assert vb == pytest.approx(va, rel=1e-9), t
