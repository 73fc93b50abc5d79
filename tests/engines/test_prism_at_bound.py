"""PRISM's threshold verdicts at the bound (engines/prism/at_bound.py): PRISM compares its
float with the bound, so 0.1 + 0.2 = 0.30000000000000004 fails P<=0.3 although the exact
value is 3/10. Such verdicts are decided again by PRISM's exact engine, or withdrawn where it
has no procedure (bounded until). Expected values derived by hand (comments)."""

from __future__ import annotations


import pytest

from generator.engines.base import AT_BOUND, UNSUPPORTED, withdrawn_at_bound
from generator.engines.prism import PrismEngine
from generator.engines.prism.at_bound import COMPANION_NAME, companions, trivial
from generator.props.files import NamedProperty

needs_prism = pytest.mark.skipif(not PrismEngine().available(), reason="PRISM not installed (set PRISM=)")

# from s=0: 0.1 and 0.2 into "t", 0.7 away; P(F "t") = 3/10 exactly
DTMC = """dtmc
module m
  s : [0..3] init 0;
  [] s=0 -> 0.1:(s'=1) + 0.2:(s'=2) + 0.7:(s'=3);
  [] s>0 -> true;
endmodule
label "t" = s=1 | s=2;
"""
# action a as the DTMC, action b into "t" for sure: Pmin(F "t") = 3/10, Pmax = 1
MDP = DTMC.replace("dtmc", "mdp").replace("[] s=0", "[a] s=0").replace("  [] s>0", "  [b] s=0 -> 1:(s'=1);\n  [] s>0")


def _props(texts):
    return [NamedProperty(name=f"q{i}", text=t, line=i + 1) for i, t in enumerate(texts)]


def _check(tmp_path, text, texts):
    path = tmp_path / "m.pm"
    path.write_text(text)
    return PrismEngine().check(model=path, properties=_props(texts), constants={}).results


def test_companions_are_the_value_forms_with_prisms_meaning_on_an_mdp():
    props = _props(['P<=0.3 [ F "t" ]', 'R{"r"}>2 [ C<=4 ]', 'P=? [ F "t" ]', 'P>=p [ F "t" ]', 'Pmax<0.5 [ F "t" ]'])
    dtmc = companions(props, "DTMC")
    assert [(c.index, c.bound, c.value.text) for c in dtmc] == [
        (0, 0.3, 'P=? [ F "t" ]'),
        (1, 2.0, 'R{"r"}=? [ C<=4 ]'),
        (4, 0.5, 'Pmax=? [ F "t" ]'),
    ]
    assert all(c.value.named and c.value.name == COMPANION_NAME.format(c.index) for c in dtmc)
    # a bound without min/max on an MDP holds for every scheduler: Pmax for <=, Rmin for >
    mdp = companions(props, "MDP")
    assert [c.value.text for c in mdp] == ['Pmax=? [ F "t" ]', 'R{"r"}min=? [ C<=4 ]', 'Pmax=? [ F "t" ]']
    assert companions(props, "POMDP") == []


def test_bounds_prism_decides_without_a_float_get_no_companion():
    """P>=1 / P<=0 on an unbounded path: PRISM's prob0/prob1 precomputation decides them;
    P>=0, P<=1, P<0, P>1 hold or fail whatever the value. A step bound keeps the guard."""
    texts = [
        'P>=1 [ F "t" ]',
        'P<=0 [ "a" U "t" ]',
        'P>=1 [ F<=5 "t" ]',
        'P>=0 [ F<=5 "t" ]',
        'P>1 [ X "t" ]',
        'P<0 [ F "t" ]',
        'P<=1 [ G "t" ]',
        'P>0.5 [ G "t" ]',
    ]
    assert [c.index for c in companions(_props(texts), "DTMC")] == [2, 7]
    assert [trivial(t) for t in texts] == [None, None, None, True, False, False, True, None]
    assert trivial('R{"r"}>=0 [ C<=3 ]') is None  # a reward is not bounded by 1


def test_a_companion_never_takes_a_users_name():
    props = [
        NamedProperty(name=COMPANION_NAME.format(1), text='P=? [ F "t" ]', line=1),
        NamedProperty(name="q", text='P<=0.3 [ F "t" ]', line=2),
    ]
    (c,) = companions(props, "DTMC")
    assert c.index == 1 and c.value.name not in {p.name for p in props}


@needs_prism
def test_a_verdict_at_the_bound_is_decided_exactly(tmp_path):
    texts = ['P=? [ F "t" ]', 'P<=0.3 [ F "t" ]', 'P>0.3 [ F "t" ]', 'P>0.31 [ F "t" ]']
    value, le, gt, clear = _check(tmp_path, DTMC, texts)
    assert value.value == 0.30000000000000004  # PRISM's float, the reproduction
    assert (le.value, le.kind) == (True, "exact")  # 3/10 <= 0.3, float said false
    assert (gt.value, gt.kind) == (False, "exact")  # 3/10 > 0.3 is false
    assert "decided by PRISM's exact engine" in le.note
    assert (clear.value, clear.kind, clear.note) == (False, "numeric", None)  # far from it
    assert [r.name for r in (value, le, gt, clear)] == ["q0", "q1", "q2", "q3"]


@needs_prism
def test_a_verdict_at_the_bound_prism_cannot_decide_exactly_is_withdrawn(tmp_path):
    """F<=5: the same 3/10 (s=0 moves once); PRISM's exact engine has no bounded until."""
    (r,) = _check(tmp_path, DTMC, ['P<=0.3 [ F<=5 "t" ]'])
    assert r.value is None and r.error.startswith(UNSUPPORTED) and withdrawn_at_bound(r)
    assert AT_BOUND in r.error and "0.3" in r.error and "Bounded until" in r.error


@needs_prism
def test_an_mdp_bound_is_judged_on_every_scheduler(tmp_path):
    """P>0.3 on the MDP: Pmin = 3/10 (action a), so not every scheduler exceeds 0.3 (PRISM's
    float Pmin 0.30000000000000004 said true); P<=0.3: Pmax = 1, false far from the bound."""
    gt, le = _check(tmp_path, MDP, ['P>0.3 [ F "t" ]', 'P<=0.3 [ F "t" ]'])
    assert (gt.value, gt.kind) == (False, "exact")
    assert (le.value, le.kind) == (False, "numeric")


@needs_prism
def test_trivial_bounds_are_decided_whatever_prisms_float(tmp_path):
    """Ten 0.1s into "t" sum to 1.0000000000000007 in PRISM's bounded until: P>1 would be
    true on the float, P<=1 false; a probability lies in [0, 1]."""
    tenths = """dtmc
module m
  x : [0..10] init 0;
  [] x=0 -> {succ};
  [] x>0 -> true;
endmodule
""".format(succ=" + ".join(f"0.1:(x'={i})" for i in range(1, 11)))
    gt, le = _check(tmp_path, tenths, ["P>1 [ F<2 x>=1 ]", "P<=1 [ F<2 x>=1 ]"])
    assert (gt.value, gt.kind, le.value, le.kind) == (False, "exact", True, "exact")
    assert "lies in [0, 1]" in gt.note
