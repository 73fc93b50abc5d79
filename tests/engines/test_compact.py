"""The compact DTMC (no round counter) answers the translated properties with exactly
the full DTMC's numbers: exact arithmetic on small horizons for every translation rule,
for every question of properties/questions.props and for the paper's property files, float
at N = 100, and the structural invariant the translation relies on."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import pytest

stormpy = pytest.importorskip("stormpy")

from generator.engines.compact import plan, translate  # noqa: E402
from generator.model.game import build_tables  # noqa: E402
from generator.paths import DEFAULT_SWEEP, PROPERTIES  # noqa: E402
from generator.pipeline.sweep import load_sweep, value_properties  # noqa: E402
from generator.props.files import read_properties  # noqa: E402
from generator.render.prism import COMPACT, MODELS, horizon_steps, render_model  # noqa: E402

stormpy.developer.set_log_level(stormpy.developer.LogLevel.OFF)

# The paper's property files and the questions, by name (a user's extra files in
# properties/ are not fixtures of this test).
SHIPPED = (
    "trust.props",
    "efficiency.props",
    "fatigue.props",
    "accuracy.props",
    "requirements.props",
    "questions.props",
)


def _values(path: Path, consts: dict, texts: list[str], *, exact: bool) -> list:
    prog = stormpy.parse_prism_program(str(path))
    prog, _ = stormpy.instantiate_constants(prog, consts)
    props = stormpy.parse_properties(";\n".join(texts), prog)
    model = stormpy.build_model[stormpy.Rational](prog, props) if exact else stormpy.build_model(prog, props)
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


def _shipped(*names: str):
    props = [p for f in names for p in read_properties(path=PROPERTIES / f)]
    return props + value_properties(props)


def _render(params, tmp_path_factory, rounds: int, **over):
    d = tmp_path_factory.mktemp(f"compact{rounds}")
    p = params.replace("game.rounds", rounds)
    for k, v in over.items():
        p = p.replace(k, v)
    tables = build_tables(p, "high")
    full = render_model(tables, "dtmc", 0.5, d)
    comp = render_model(tables, COMPACT, 0.5, d)
    for m in (full, comp):
        m.path.write_text(m.text)
    return full, comp, horizon_steps(rounds)


@pytest.fixture(scope="module")
def small(params, tmp_path_factory):
    return _render(params, tmp_path_factory, 2)


@pytest.fixture(scope="module")
def tiny(params, tmp_path_factory):
    """N = 4 rounds with 4 fatigue levels: small enough for exact arithmetic, long enough
    for windows inside the run."""
    return _render(params, tmp_path_factory, 4, **{"fatigue.levels": 3})


def _assert_equal_exactly(full, comp, texts, bindings):
    plans = [plan(t, full.text, comp.text) for t in texts]
    missing = [t for t, pl in zip(texts, plans) if pl is None]
    assert missing == []
    for consts in bindings:
        a = _values(full.path, consts, texts, exact=True)
        b = _values(comp.path, consts, [pl.text for pl in plans], exact=True)
        for t, pl, va, vb in zip(texts, plans, a, b):
            if pl.complement and not isinstance(vb, bool):
                vb = 1 - vb
            assert va == vb, (t, pl, consts, va, vb)


# Every rule of compact_translate at N = 4 (K = 13): windows inside the run, at its end,
# past it; G as a complement; U with a round window; X; nested bounded operators; rewards.
RULE_CASES = [
    "P=? [ F (r<2 & ah=2 & out=2) ]",
    "P=? [ F (r>=2 & r<=3 & ah=1 & out=2) ]",
    "P=? [ F (2<=r & trust>=5) ]",
    "P=? [ G !(ah=3) ]",
    "P=? [ G (r<3 => fa<2) ]",
    "P>=0.5 [ G !(ah=3) ]",
    "P<0.2 [ G (r<=1 => ah!=1) ]",
    "P=? [ F fa>=2 ]",
    "P=? [ F<=7 ah=3 ]",
    "P=? [ F[4,9] ah=1 ]",
    "P=? [ F[11,40] trust>=4 ]",
    "P=? [ F[12,20] trust>=4 ]",
    "P=? [ F<8 works ]",
    "P=? [ X ah=1 ]",
    "P=? [ !(ah=1 & out=2) U (r>=1 & r<3 & ah=1 & out=2) ]",
    "P=? [ ah!=3 U<=8 trust>=5 ]",
    "P=? [ ah!=3 U trust>=6 ]",
    'P=? [ F "end" & trust=3 ]',
    "P=? [ F (r=N & fa=1) ]",
    "P=? [ F (r<2 & trust>=4 & P>=0.3 [ F<=3 trust<=3 ]) ]",
    "P=? [ G (!(r<3 & ph=3 & ah=1) | P<0.9 [ F<=2 ah=1 ]) ]",
    "P=? [ F (r<2 & qc>0.5) ]",
    "P=? [ F (r>N & trust=1) ]",
    'R{"checks"}=? [ C<=7 ]',
    'R{"checks"}=? [ C<=40 ]',
    'R{"time"}=? [ F "end" ]',
    'R{"errors"}=? [ F r>=2 ]',
    'R{"checks"}=? [ I=6 ]',
    'R{"checks"}=? [ I=20 ]',
    'R{"trust_end"}=? [ F "end" ]',
    'R{"trust_end"}=? [ C<=5 ]',
    'R{"trust_end"}=? [ C<=30 ]',
    'R{"fatigue_end"}=? [ I=12 ]',
    'R{"fatigue_end"}=? [ I=7 ]',
    'R{"trust"}=? [ C<=13 ]',
    'R{"c_rate"}>=0.5 [ F "end" ]',
    'R{"fatigue_end"}=? [ F r>=1 ]',
    # a reward to a target reached at one fixed step, its window ending before the end (issue 28)
    'R{"time"}=? [ F r=2 ]',
    'R{"errors"}=? [ F (r=1 | r=3) ]',
    'R{"checks"}=? [ F r<=1 ]',
    'R{"trust_end"}=? [ F r=N-1 ]',
    'R{"fatigue_end"}=? [ F r=N ]',
]

# Outside the fragment: checked on the full model (never a wrong compact answer).
FULL_ONLY = [
    'P=? [ F ("end" & task=0) ]',
    "P=? [ F (r<2 | trust>=6) ]",
    "P=? [ F (trust>=6 & F trust<3) ]",
    "P=? [ F (r>=2 & P>=0.5 [ F trust<3 ]) ]",
    "P=? [ F (r>=3 & P>=0.5 [ F<=9 trust<3 ]) ]",
    'R{"checks"}=? [ F ah=3 ]',
    'R{"time"}=? [ F (r=2 & trust>=4) ]',
    "P=? [ F mod(r,2)=0 ]",
    "P=? [ F nosuchvar=1 ]",
    'P=? [ F "nolabel" ]',
    "filter(max, P=? [ F trust=1 ], ph=1)",
    'R{"checks"}=? [ F<=5 ah=3 ]',
    "P=? [ F trust=1 ] & P>0 [ F trust=2 ]",
]


def test_every_rule_equals_the_full_model_exactly(tiny):
    full, comp, _ = tiny
    _assert_equal_exactly(full, comp, RULE_CASES, [{"x": 2, "p": stormpy.Rational("1/2")}])


@pytest.mark.parametrize("x,p", [(0, "7/10"), (1, "3/10")])
def test_every_rule_equals_the_full_model_exactly_other_points(tiny, x, p):
    full, comp, _ = tiny
    _assert_equal_exactly(full, comp, RULE_CASES, [{"x": x, "p": stormpy.Rational(p)}])


@pytest.mark.parametrize("text", FULL_ONLY)
def test_outside_the_fragment_goes_to_the_full_model(tiny, text):
    full, comp, _ = tiny
    assert plan(text, full.text, comp.text) is None


@pytest.mark.parametrize("x,p", [(2, "1/2"), (0, "7/10")])
def test_every_question_equals_the_full_model_exactly(tiny, x, p):
    """properties/questions.props at N = 4: those that translate at this horizon are equal
    exactly (the others ask about rounds 50..99 or look 30 steps ahead of round 89: at
    N = 4 they go to the full model; at N = 100 all of them translate, test below)."""
    full, comp, _ = tiny
    qs = read_properties(path=PROPERTIES / "questions.props")
    assert len(qs) >= 10
    texts = [q.text for q in qs if plan(q.text, full.text, comp.text) is not None]
    assert len(texts) >= 10
    _assert_equal_exactly(full, comp, texts, [{"x": x, "p": stormpy.Rational(p)}])


def test_every_shipped_property_translates_at_the_paper_horizon():
    """At N = 100 every shipped property and question runs on the compact form."""
    full = (MODELS / "hrc_high_p0.5.pm").read_text()
    untranslated = [p.name for p in _shipped(*SHIPPED) if plan(p.text, full) is None]
    assert untranslated == []


def test_the_paper_sweep_checks_the_questions():
    assert PROPERTIES / "questions.props" in load_sweep(DEFAULT_SWEEP).property_files


@pytest.mark.parametrize("x", [0, 1, 2])
def test_compact_equals_full_exactly(small, x):
    full, comp, k = small
    props = _shipped(*SHIPPED[:5])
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
    before, at = _values(
        full.path, {"x": 2, "p": stormpy.Rational("1/2")}, [f'P=? [ F<{k} "end" ]', f'P=? [ F<={k} "end" ]'], exact=True
    )
    assert before == 0 and at == 1
    assert k == 1 + 3 * 2


def test_translation_rules():
    k = 301
    model = (
        "const int N = 100;\nmodule m\n  trust : [1..7] init 1;\n  ph : [0..3] init 0;\n"
        "  r : [0..N] init 0;\nendmodule\n"
        'rewards "a"\n  ph=3 : 1;\nendrewards\nrewards "b"\n  ph=3 & r=2 : 1;\nendrewards\n'
        'rewards "trust_end"\n  ph=3 & r=N-1 : trust;\nendrewards\n'
    )
    compact = model.replace("  r : [0..N] init 0;\n", "").replace("ph=3 & r=N-1 : trust", "ph=1 : trust")
    assert translate('R{"a"}=? [ F "end" ]', k, model, compact) == 'R{"a"}=? [ C<=301 ]'
    assert translate('R{"a"}>=0.9 [ F "end" ]', k, model, compact) == 'R{"a"}>=0.9 [ C<=301 ]'
    assert translate('R{"b"}=? [ F "end" ]', k, model, compact) is None  # uses the counter
    assert translate('R{"trust_end"}=? [ F "end" ]', k, model, compact) == 'R{"trust_end"}=? [ I=301 ]'
    assert translate('R{"nope"}=? [ F "end" ]', k, model, compact) is None
    assert translate('P=? [ F "end" & trust=3 ]', k, model, compact) == "P=? [ F[301,301] trust=3 ]"
    assert translate('P>=0.8 [ F "end" & trust>=4 ]', k, model, compact) == "P>=0.8 [ F[301,301] trust>=4 ]"
    assert translate('P=? [ F "end" ]', k, model, compact) == "P=? [ F[301,301] true ]"
    assert translate('P=? [ F "end" & r=1 ]', k, model, compact) == "P=? [ F<=0 false ]"
    assert translate("P=? [ F (r<10 & trust=1) ]", k, model, compact) == "P=? [ F<=30 trust=1 ]"
    assert translate('P=? [ F "end" & "fail" ]', k, model, compact) is None
    assert translate("P=? [ F trust=1 ]", k, model, compact) == "P=? [ F<=301 trust=1 ]"
    g = plan("P=? [ G trust>=2 ]", model, compact)
    assert g is not None and g.complement and g.text == "P=? [ F<=301 !(trust>=2) ]"
    g = plan("P>=0.9 [ G trust>=2 ]", model, compact)
    assert g is not None and g.text == "P<=0.1 [ F<=301 !(trust>=2) ]"


def test_compact_equals_full_at_100_rounds(params, tmp_path):
    full_path = MODELS / "hrc_high_p0.5.pm"
    full_text = full_path.read_text()
    comp = render_model(build_tables(params, "high"), COMPACT, 0.5, tmp_path)
    comp.path.write_text(comp.text)
    texts = [
        'R{"time"}=? [ F "end" ]',
        'R{"trust_end"}=? [ F "end" ]',
        'R{"fatigue_end"}=? [ F "end" ]',
        'P=? [ F "end" & trust=7 ]',
    ]
    texts += [q.text for q in read_properties(path=PROPERTIES / "questions.props")]
    plans = [plan(t, full_text, comp.text) for t in texts]
    a = _values(full_path, {"x": 2, "p": 0.5}, texts, exact=False)
    b = _values(comp.path, {"x": 2, "p": 0.5}, [p.text for p in plans], exact=False)
    for t, pl, va, vb in zip(texts, plans, a, b):
        if pl.complement and not isinstance(vb, bool):
            vb = 1 - vb
        assert vb == pytest.approx(va, rel=1e-9, abs=1e-12), t
