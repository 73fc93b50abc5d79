"""A probability bound of 0 or 1 is decided by graph analysis (engines/storm/qualitative.py),
so a float of 1 - 1e-16 never flips it, on the full model, on the compact fast path, in
float and in exact mode; PRISM (its prob0/prob1 precomputation on the full model) agrees.

Expected values are derived by hand from the model's graph (comments), or from PRISM."""

from __future__ import annotations

from pathlib import Path

import pytest

stormpy = pytest.importorskip("stormpy")

from generator.engines.base import withdrawn_at_bound  # noqa: E402
from generator.engines.compact import check_with_compact  # noqa: E402
from generator.engines.prism import PrismEngine  # noqa: E402
from generator.engines.storm import StormEngine  # noqa: E402
from generator.model.game import build_tables  # noqa: E402
from generator.props.files import NamedProperty  # noqa: E402
from generator.render.prism import COMPACT, horizon_steps, render_model  # noqa: E402

stormpy.developer.set_log_level(stormpy.developer.LogLevel.OFF)

# x=0 moves to each of x=1..10 with probability 0.1 (sum 1, but ten 0.1s add up to
# 0.9999999999999999 in floats); x=1..10 stay or move to x=11 ("done") with 0.5 each.
TENTHS = """dtmc
module m
  x : [0..11] init 0;
  [] x=0 -> {succ};
  [] x>=1 & x<=10 -> 0.5:(x'=11) + 0.5:(x'=x);
  [] x=11 -> true;
endmodule
label "done" = x=11;
""".format(succ=" + ".join(f"0.1:(x'={i})" for i in range(1, 11)))

HAND = [
    # every successor of x=0 has x>=1: P(F<=1 x>=1) = 10 * 1/10 = 1 exactly
    ("P>=1 [ F<=1 x>=1 ]", True),
    ("P<1 [ F<=1 x>=1 ]", False),
    ("P>0 [ F<=1 x>=1 ]", True),
    ("P<=0 [ F<=1 x>=1 ]", False),
    # x=11 is two steps away from x=0: no path reaches it within 1 step
    ('P>0 [ F<=1 "done" ]', False),
    ('P<=0 [ F<=1 "done" ]', True),
    # at exactly step 2: x=11 with 1/2 (positive, not 1)
    ('P>0 [ F[2,2] "done" ]', True),
    ('P>=1 [ F[2,2] "done" ]', False),
    # at step 1 x is in 1..10, never 11: the window [1,1] has probability 0
    ('P<=0 [ F[1,1] "done" ]', True),
    # unbounded: from x=1..10, x=11 is reached with probability 1 (1/2 per step), although
    # the path that stays at x=1 forever exists (probability 0): prob1, not "every path"
    ('P>=1 [ F "done" ]', True),
    ('P<1 [ F "done" ]', False),
    ('P>=1 [ x<11 U "done" ]', True),
    # steps 2..3: x=11 at step 2 with 1/2, by step 3 with 3/4
    ('P>0 [ F[2,3] "done" ]', True),
    ('P<1 [ F[2,3] "done" ]', True),
    # strict step bound: <2 is <=1
    ("P>=1 [ F<2 x>=1 ]", True),
    # until whose left side fails at x=0: P(x>0 U "done") = 0 from x=0
    ('P<=0 [ x>0 U "done" ]', True),
    ('P>0 [ x>0 U<=5 "done" ]', False),
    # a probability lies in [0, 1]
    ("P>1 [ F<=1 x>=1 ]", False),
    ("P<=1 [ F<=1 x>=1 ]", True),
    ('P>=0 [ F "done" ]', True),
]


@pytest.fixture(scope="module")
def tenths(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("qual") / "tenths.pm"
    path.write_text(TENTHS)
    return path


def _props(texts):
    return [NamedProperty(name=f"q{i}", text=t, line=i + 1) for i, t in enumerate(texts)]


def test_plain_storm_flips_the_bound_on_floats(tenths):
    """The reproduction: Storm's own float comparison of 0.9999999999999999 with 1."""
    prog = stormpy.parse_prism_program(str(tenths))
    props = stormpy.parse_properties("P=? [ F<=1 x>=1 ]; P>=1 [ F<=1 x>=1 ]", prog)
    model = stormpy.build_model(prog, props)
    value = stormpy.model_checking(model, props[0], only_initial_states=True).get_value(0)
    assert value < 1.0
    assert not stormpy.model_checking(model, props[1], only_initial_states=True)[0]


@pytest.mark.parametrize("exact", [False, True])
def test_hand_derived_bounds(tenths, exact):
    texts = [t for t, _ in HAND]
    run = StormEngine().check(model=tenths, properties=_props(texts), constants={}, exact=exact)
    got = {r.text: (r.value, r.error) for r in run.results}
    assert got == {t: (want, None) for t, want in HAND}
    for r in run.results:
        assert r.kind == "exact" and ("graph analysis" in r.note or "every probability" in r.note), r


TREES = [
    ('P>=1 [ F<=1 x>=1 ] & P>0 [ F "done" ]', True),
    ("P<1 [ F<=1 x>=1 ] | false", False),
    # x=0 by its successors, x=1..11 at step 0: all 12 states
    ("filter(count, P>=1 [ F<=1 x>=1 ])", 12.0),
]


@pytest.mark.parametrize("exact", [False, True])
def test_bounds_inside_a_formula_tree_are_decided_by_graph(tenths, exact):
    run = StormEngine().check(model=tenths, properties=_props([t for t, _ in TREES]), constants={}, exact=exact)
    assert [(r.value, r.error) for r in run.results] == [(want, None) for _, want in TREES]


def test_a_quantitative_bound_is_not_decided_by_graph(tenths):
    run = StormEngine().check(model=tenths, properties=_props(['P>=0.5 [ F[2,2] "done" ]']), constants={})
    r = run.results[0]
    assert r.value is True and "graph" not in (r.note or "")


@pytest.mark.skipif(not PrismEngine().available(), reason="PRISM not installed (set PRISM=)")
def test_prism_agrees_on_the_unbounded_bounds(tenths):
    """PRISM decides unbounded until by its prob0/prob1 precomputation: the same answers."""
    texts = [t for t, _ in HAND if "F<" not in t and "F[" not in t and "U<=" not in t]
    prism = PrismEngine().check(model=tenths, properties=_props(texts), constants={})
    storm = StormEngine().check(model=tenths, properties=_props(texts), constants={})
    assert [r.value for r in prism.results] == [r.value for r in storm.results] == [dict(HAND)[t] for t in texts]


@pytest.mark.skipif(not PrismEngine().available(), reason="PRISM not installed (set PRISM=)")
def test_prism_withdraws_a_step_bounded_verdict_at_the_bound(tenths):
    """P>=1 [ F<2 x>=1 ] is 1 exactly, PRISM's float 1.0000000000000007 (ten 0.1s): it has no
    precomputation for a step bound and its exact engine no bounded until, so the verdict is
    withdrawn, not reported from the float (engines/prism/at_bound.py)."""
    (r,) = PrismEngine().check(model=tenths, properties=_props(["P>=1 [ F<2 x>=1 ]"]), constants={}).results
    assert r.value is None and withdrawn_at_bound(r) and "Bounded until" in r.error


# x=0 chooses a (to x=1 or x=2, 1/2 each) or b (stay); x=1, x=2 absorb.
CHOICE = """mdp
module m
  x : [0..2] init 0;
  [a] x=0 -> 0.5:(x'=1) + 0.5:(x'=2);
  [b] x=0 -> (x'=0);
  [] x>0 -> true;
endmodule
"""

HAND_MDP = [
    # Pmax(F x=1) = 1/2 (choose a once), Pmin = 0 (b forever)
    ("Pmax>=1 [ F x=1 ]", False),
    ("Pmax>0 [ F x=1 ]", True),
    # Pmax(F x>0) = 1 (a), Pmin(F x>0) = 0 (b)
    ("Pmax>=1 [ F x>0 ]", True),
    ("Pmin>0 [ F x>0 ]", False),
    ("Pmin<=0 [ F x>0 ]", True),
    # PRISM's meaning of a bound on an MDP: for every scheduler (Pmin for >=, >)
    ("P>=1 [ F x>0 ]", False),
    ("P>0 [ F x=2 ]", False),
]


@pytest.mark.parametrize("exact", [False, True])
def test_hand_derived_mdp_bounds(tmp_path, exact):
    path = tmp_path / "choice.nm"
    path.write_text(CHOICE)
    texts = [t for t, _ in HAND_MDP]
    run = StormEngine().check(model=path, properties=_props(texts), constants={}, exact=exact)
    assert [(r.value, r.error) for r in run.results] == [(want, None) for _, want in HAND_MDP]
    assert all("prob0/prob1 m" in r.note for r in run.results)


# --- the paper model: compact fast path against the full model -----------------------------

PAPER = [
    # every path of the full model reaches "end" at step K (an acyclic chain): probability 1
    ('P>=1 [ F "end" ]', True),
    ('P<1 [ F "end" ]', False),
    ('P>0 [ F "end" ]', True),
    ('P<=0 [ F "end" ]', False),
    ('P>1 [ F "end" ]', False),
    ('P<=1 [ F "end" ]', True),
    # r never exceeds N
    ("P>=1 [ G !(r>N) ]", True),
]


@pytest.fixture(scope="module")
def paper(params, tmp_path_factory):
    d = tmp_path_factory.mktemp("qual_paper")
    tables = build_tables(params.replace("game.rounds", 3), "high")
    full = render_model(tables, "dtmc", 0.5, d)
    comp = render_model(tables, COMPACT, 0.5, d)
    for m in (full, comp):
        m.path.write_text(m.text)
    return full, comp, horizon_steps(3)


def _fast(engine, paper, texts, *, exact=False):
    full, comp, horizon = paper
    return check_with_compact(
        engine,
        full_path=full.path,
        full_text=full.text,
        compact_path=comp.path,
        compact_text=comp.text,
        horizon=horizon,
        properties=_props(texts),
        constants={"x": 2, "p": 0.5},
        exact=exact,
    )


@pytest.mark.parametrize("exact", [False, True])
def test_compact_path_gives_the_full_models_answer(paper, exact):
    texts = [t for t, _ in PAPER]
    run = _fast(StormEngine(), paper, texts, exact=exact)
    assert [r.value for r in run.results] == [want for _, want in PAPER]
    for r in run.results:  # all on the compact form, none by a float comparison
        assert "checked on the compact form" in r.note and r.kind == "exact", r
    full = StormEngine().check(model=paper[0].path, properties=_props(texts), constants={"x": 2, "p": 0.5}, exact=exact)
    assert [r.value for r in full.results] == [want for _, want in PAPER]


def test_the_compact_forms_float_is_below_one(paper):
    """Why the graph matters here: the compact form's step-bounded value is not 1 in floats."""
    r = _fast(StormEngine(), paper, ['P=? [ F "end" ]']).results[0]
    assert r.value != 1.0 and abs(r.value - 1.0) < 1e-12


@pytest.mark.skipif(not PrismEngine().available(), reason="PRISM not installed (set PRISM=)")
def test_prism_on_the_fast_path_uses_the_full_model_for_a_bound_of_0_or_1(paper):
    """PRISM compares a step-bounded value with the bound as a float (the compact form gave
    P>1 [ F "end" ] = true): such properties go to the full model, where PRISM's
    precomputation decides them; its answers are the hand-derived ones."""
    texts = [t for t, _ in PAPER] + ['P>=0.5 [ F "end" & trust>=4 ]']
    run = _fast(PrismEngine(), paper, texts)
    assert [r.value for r in run.results[:-1]] == [want for _, want in PAPER]
    for r in run.results[:-1]:
        assert "checked on the full model" in r.note, r
    assert "checked on the compact form" in run.results[-1].note
    storm = _fast(StormEngine(), paper, texts[-1:]).results[0]
    assert run.results[-1].value == storm.value


# --- a quantitative bound at the value: requirements' R{..}>=b [ F "end" ] = C<=K ----------


@pytest.fixture(scope="module")
def paper2(params, tmp_path_factory):
    """N = 2: at x=1 (single-round) the full model's c_rate is exactly 1 and its fatigue
    exactly 73/2000 (exact rational arithmetic below), while the compact form's C<=7 gives
    0.9999999999999999 and 0.03649999999999999 in floats."""
    d = tmp_path_factory.mktemp("qual_paper2")
    tables = build_tables(params.replace("game.rounds", 2), "high")
    full = render_model(tables, "dtmc", 0.5, d)
    comp = render_model(tables, COMPACT, 0.5, d)
    for m in (full, comp):
        m.path.write_text(m.text)
    return full, comp, horizon_steps(2)


REQUIREMENT_FORM = [
    ('R{"c_rate"}>=1 [ F "end" ]', True),
    ('R{"c_rate"}<1 [ F "end" ]', False),
    ('R{"fatigue"}<=0.0365 [ F "end" ]', True),
    ('R{"fatigue"}>0.0365 [ F "end" ]', False),
]


def test_a_reward_bound_at_the_value_is_decided_exactly_on_the_compact_path(paper2):
    full, _, _ = paper2
    consts = {"x": 1, "p": 0.5}
    exact = StormEngine().check(
        model=full.path,
        constants=consts,
        exact=True,
        properties=_props(['R{"c_rate"}=? [ F "end" ]', 'R{"fatigue"}=? [ F "end" ]']),
    )
    assert [r.exact for r in exact.results] == ["1", "73/2000"]  # the bounds sit at the values
    texts = [t for t, _ in REQUIREMENT_FORM]
    run = check_with_compact(
        StormEngine(),
        full_path=full.path,
        full_text=full.text,
        compact_path=paper2[1].path,
        compact_text=paper2[1].text,
        horizon=paper2[2],
        properties=_props(texts),
        constants=consts,
    )
    assert [r.value for r in run.results] == [want for _, want in REQUIREMENT_FORM]
    for r in run.results:
        assert "decided in exact arithmetic" in r.note and "C<=7" in r.note, r


@pytest.mark.skipif(not PrismEngine().available(), reason="PRISM not installed (set PRISM=)")
def test_prism_agrees_on_the_reward_bounds_at_the_value(paper2):
    full, _, _ = paper2
    texts = [t for t, _ in REQUIREMENT_FORM]
    run = PrismEngine().check(model=full.path, properties=_props(texts), constants={"x": 1, "p": 0.5})
    assert [r.value for r in run.results] == [want for _, want in REQUIREMENT_FORM]


@pytest.mark.skipif(not PrismEngine().available(), reason="PRISM not installed (set PRISM=)")
def test_prism_on_the_compact_path_at_the_bound_asks_the_full_model(paper2):
    """On the compact form PRISM's C<=7 values are 0.9999999999999999 and 0.03649999999999999,
    at the bounds 1 and 0.0365; its exact engine has no C<=k, so each verdict is withdrawn
    there (engines/prism/at_bound.py) and asked again on the full model (F "end"), where the
    exact engine decides it: the exact answers of the Storm test above."""
    full, comp, horizon = paper2
    texts = [t for t, _ in REQUIREMENT_FORM]
    run = check_with_compact(
        PrismEngine(),
        full_path=full.path,
        full_text=full.text,
        compact_path=comp.path,
        compact_text=comp.text,
        horizon=horizon,
        properties=_props(texts),
        constants={"x": 1, "p": 0.5},
    )
    assert [r.value for r in run.results] == [want for _, want in REQUIREMENT_FORM]
    for r in run.results:
        assert r.ok and "the compact form's value is at the bound" in r.note, r
