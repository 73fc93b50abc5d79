"""The one query-shape classifier (generator/props/pctl.py), read off the tree of PRISM's
grammar (generator/props/prism_lang.py).

Expected shapes are read off the property texts by hand (PRISM manual, "Property
specification"); the regexes it replaced are kept here to show that, on the shapes they
knew, the classifier gives the same answers.
"""

from __future__ import annotations

import doctest
import re
from pathlib import Path

import pytest

from generator.props import pctl
from generator.props.pctl import PathFormula, classify


def test_named_reward_query_with_threshold():
    q = classify('"req": R{"c_rate"}>=0.9 [ F "end" ]')
    assert (q.name, q.text, q.kind, q.reward, q.direction) == (
        "req",
        'R{"c_rate"}>=0.9 [ F "end" ]',
        "R",
        "c_rate",
        None,
    )
    assert (q.comparison, q.threshold, q.threshold_value) == (">=", "0.9", 0.9)
    assert q.path == PathFormula(kind="F", text='F "end"', target='"end"')
    assert q.value_text() == 'R{"c_rate"}=? [ F "end" ]'
    assert not q.is_value_query


@pytest.mark.parametrize(
    "text, kind, bound, lower, upper, left, target",
    [
        ('P=? [ F<=10 "goal" ]', "F", "<=10", None, "10", None, '"goal"'),
        ("P=? [ F[3,3] x=1 ]", "F", "[3,3]", "3", "3", None, "x=1"),
        ('P=? [ F>=2 "a" ]', "F", ">=2", "2", None, None, '"a"'),
        ('P=? [ G<(T+1) !"crash" ]', "G", "<(T+1)", None, "(T+1)", None, '!"crash"'),
        ("P=? [ X (x=2) ]", "X", None, None, None, None, "(x=2)"),
        ('P=? [ !"a" U<=5 (x>1 & y=0) ]', "U", "<=5", None, "5", '!"a"', "(x>1 & y=0)"),
        ('P=? [ "a" W "b" ]', "W", None, None, None, '"a"', '"b"'),
        ('R{"r"}=? [ C<=5 ]', "C", "<=5", None, "5", None, None),
        ('R{"r"}=? [ C ]', "C", None, None, None, None, None),
        ('R{"r"}=? [ I=100 ]', "I", "=100", "100", "100", None, None),
        ('R{"r"}=? [ LRA ]', "LRA", None, None, None, None, None),
        ('R{"r"}=? [ S ]', "S", None, None, None, None, None),
        ('R{"r"}=? [ F "end" ]', "F", None, None, None, None, '"end"'),
    ],
)
def test_path_formulas(text, kind, bound, lower, upper, left, target):
    p = classify(text).path
    assert p is not None
    assert (p.kind, p.bound, p.lower, p.upper, p.left, p.target) == (kind, bound, lower, upper, left, target)


@pytest.mark.parametrize(
    "text, kind, reward, direction, comparison, threshold",
    [
        ('Pmax=? [ F "goal" ]', "P", None, "max", "=?", None),
        ('Pmin<0.25 [ F "goal" ]', "P", None, "min", "<", "0.25"),
        ('R{"time"}min=? [ F "goal" ]', "R", "time", "min", "=?", None),
        ('Rmax=? [ F "goal" ]', "R", None, "max", "=?", None),
        ("R=? [ C<=3 ]", "R", None, None, "=?", None),
        ('P>=p [ F "a" ]', "P", None, None, ">=", "p"),
        ('P>1/2 [ F "a" ]', "P", None, None, ">", "1/2"),
    ],
)
def test_operator_heads(text, kind, reward, direction, comparison, threshold):
    q = classify(text)
    assert (q.kind, q.reward, q.direction, q.comparison, q.threshold) == (
        kind,
        reward,
        direction,
        comparison,
        threshold,
    )


def test_bound_of():
    assert pctl.bound_of('R{"c_rate"}>=0.9 [ F "end" ]') == (">=", 0.9, 'R{"c_rate"}=? [ F "end" ]')
    assert pctl.bound_of('P<0.25 [ F "end" & trust=1 ]') == ("<", 0.25, 'P=? [ F "end" & trust=1 ]')
    assert pctl.bound_of('R{"time"}=? [ F "end" ]') is None and pctl.bound_of('P>=p [ F "a" ]') is None


def test_thresholds_that_are_not_numbers_have_no_value_text():
    assert classify('P>=p [ F "a" ]').value_text() is None  # a constant: not a number literal
    assert classify('P>1/2 [ F "a" ]').value_text() is None
    assert classify('P=? [ F "a" ]').value_text() is None
    assert classify('Pmax>=0.5 [ F<=3 "g" ]').value_text() == 'Pmax=? [ F<=3 "g" ]'


@pytest.mark.parametrize(
    "text",
    [
        'P=? [ F "a" ] + 1',  # arithmetic over queries
        'P>=0.5 [ F "a" ] & P<0.2 [ F "b" ]',
        'S=? [ "a" ]',  # steady state: not a P/R shape
        'x>2 & "a"',
        "",
        'P=? [ F "a"',  # unbalanced
        'filter(max, P=? [ F "a" ]) + 1',
    ],
)
def test_other(text):
    q = classify(text)
    assert q.kind == "other" and q.path is None and q.value_text() is None


def test_unknown_path_shape_is_marked_not_guessed():
    q = classify('P=? [ "a" R "b" ]')
    assert q.kind == "P" and q.path is not None and q.path.kind == "other"


def test_filter_and_multi():
    q = classify('filter(max, R{"r"}=? [ F "end" ], x<=2)')
    assert (q.kind, q.filter_op, q.filter_states) == ("filter", "max", "x<=2")
    assert q.arguments_text == ("max", 'R{"r"}=? [ F "end" ]', "x<=2")
    assert q.arguments[0].kind == "R" and q.arguments[0].reward == "r"
    q = classify('filter(forall, P>0 [ F "a" ])')
    assert (q.filter_op, q.filter_states, len(q.arguments)) == ("forall", None, 1)
    q = classify('multi(Pmax=? [ F "a" ], R{"c"}<=3 [ C ])')
    assert q.kind == "multi" and [a.kind for a in q.arguments] == ["P", "R"]
    assert q.arguments[1].threshold_value == 3.0


def test_conjuncts_and_mentions():
    q = classify('P=? [ F "end" & (fa=2 | r>1) & trust = 3 ]')
    assert q.target_conjuncts() == ('"end"', "(fa=2 | r>1)", "trust = 3")
    assert q.mentions({"r"}) and q.mentions({"trust"}) and not q.mentions({"end", "x"})
    assert not classify('R{"r"}=? [ F "end" ]').mentions({"r"})  # a reward name, not a variable


def test_text_facts():
    text = 'R=? [ F "a" ] + Rmax=? [ C ] + R{"x"}=? [ F "b" ] + R min<3 [ C ] + P=? [ F "c" & R{"y"}>1 [ F "d" ] ]'
    assert pctl.reward_names(text) == ["x", "y"]
    assert pctl.labels(text) == ["a", "b", "c", "d"]
    assert pctl.has_unnamed_reward(text) and not pctl.has_unnamed_reward('R{"x"}=? [ C ]')
    assert pctl.has_reward_operator('R{"x"}=? [ C ]') and not pctl.has_reward_operator('P=? [ F "R" ]')
    assert pctl.with_default_reward(text, "t") == (
        'R{"t"}=? [ F "a" ] + R{"t"}max=? [ C ] + R{"x"}=? [ F "b" ] + R{"t"} min<3 [ C ] + '
        'P=? [ F "c" & R{"y"}>1 [ F "d" ] ]'
    )
    assert pctl.split_name('"n" :  P=? [ F "a" ]') == ("n", 'P=? [ F "a" ]', 7)
    assert pctl.split_name('P=? [ F "a" ]') == (None, 'P=? [ F "a" ]', 0)


# --- the regexes it replaced, on the shapes they knew ---------------------------------------

_OLD_BOUND = re.compile(r"^(\s*(?:P|R(?:\{[^}]*\})?))\s*(>=|<=|>|<)\s*([0-9.eE+-]+)\s*\[")  # pipeline/sweep.py
_OLD_SIM_R = re.compile(r'^\s*R\{"([^"]+)"\}\s*=\?\s*\[\s*F\s+"end"\s*\]\s*$')  # engines/sim.py
_OLD_SIM_P = re.compile(r'^\s*P\s*=\?\s*\[\s*F\s+"end"\s*&\s*(trust|fa)\s*=\s*(\d+)\s*\]\s*$')
_OLD_SIM_TERM = re.compile(r'^\s*P\s*=\?\s*\[\s*F\s+"end"\s*\]\s*$')
_OLD_UNNAMED_R = re.compile(r"(?<![A-Za-z0-9_])R(?=(?:min|max)?\s*(?:=|<|>|\[))")  # engines/storm.py

SHAPES = [
    'R{"c_rate"}>=0.9 [ F "end" ]',
    'R{"fatigue"}<=5 [ F "end" ]',
    'P>=0.8 [ F "end" & trust>=4 ]',
    'P<0.25 [ F "end" & trust=1 ]',
    'R{"time"}=? [ F "end" ]',
    'P=? [ F "end" ]',
    'P=? [F "end"]',
    'P=? [ F "end" & fa=3 ]',
    'P=? [ F "end" & trust = 10 ]',
    'R{"x"}>1e-3 [ C<=4 ]',
    'P=? [ F "end" & fa=3 & trust=1 ]',
    'R{"time"}=? [ F<=3 "end" ]',
    'P=? [ G "end" ]',
    'R=? [ F "end" ]',
    "Rmax=? [ C ]",
    'R{"a"}min=? [ F "end" ]',
]


@pytest.mark.parametrize("text", SHAPES)
def test_same_answers_as_the_regexes_it_replaced(text):
    q = classify(text)
    m = _OLD_BOUND.match(text)
    if m:
        assert (q.comparison, q.threshold_value, q.value_text()) == (
            m.group(2),
            float(m.group(3)),
            _OLD_BOUND.sub(lambda g: f"{g.group(1)}=? [", text, count=1),
        )
    else:
        assert q.direction is not None or q.value_text() is None
    end_r = (
        q.kind == "R"
        and q.direction is None
        and q.is_value_query
        and q.path is not None
        and q.path.kind == "F"
        and q.path.bound is None
        and q.target_conjuncts() == ('"end"',)
    )
    assert (end_r and q.reward is not None) == bool(_OLD_SIM_R.match(text))
    end_p = (
        q.kind == "P"
        and q.direction is None
        and q.is_value_query
        and q.path is not None
        and q.path.kind == "F"
        and q.path.bound is None
    )
    assert (end_p and q.target_conjuncts() == ('"end"',)) == bool(_OLD_SIM_TERM.match(text))
    old_p = _OLD_SIM_P.match(text)
    new_p = (
        end_p
        and len(q.target_conjuncts()) == 2
        and q.target_conjuncts()[0] == '"end"'
        and re.match(r"^(trust|fa)\s*=\s*(\d+)$", q.target_conjuncts()[1])
    )
    assert bool(new_p) == bool(old_p)
    assert pctl.with_default_reward(text, "t") == _OLD_UNNAMED_R.sub('R{"t"}', text)


def test_module_examples_run():
    result = doctest.testmod(pctl)
    assert result.attempted >= 3 and result.failed == 0


# --- read off PRISM's tree (generator/props/prism_lang.py), not a second tokenizer ----------


@pytest.mark.parametrize(
    "text, kind, bound, left, target, conjuncts",
    [
        # PrismParser.jj: U binds looser than F, so `F "a" U "b"` is `(F "a") U "b"`
        ('P=? [ F "a" U "b" ]', "U", None, 'F "a"', '"b"', ('"b"',)),
        # a state filter belongs to the operator, not to the path's target
        ('P=? [ F "six" {s<7}{max} ]', "F", None, None, '"six"', ('"six"',)),
        # X takes a step bound like F
        ('P>=0.5 [ X<=2 "a" ]', "X", "<=2", None, '"a"', ('"a"',)),
        # & binds tighter than |: one conjunct, not two
        ('P=? [ F "end" | x=1 & y=2 ]', "F", None, None, '"end" | x=1 & y=2', ('"end" | x=1 & y=2',)),
        ('P=? [ F ("end" & trust=1) ]', "F", None, None, '("end" & trust=1)', ('("end" & trust=1)',)),
    ],
)
def test_shapes_follow_prisms_grammar(text, kind, bound, left, target, conjuncts):
    q = classify(text)
    assert (q.path.kind, q.path.bound, q.path.left, q.path.target) == (kind, bound, left, target)
    assert q.target_conjuncts() == conjuncts


def test_text_that_does_not_parse_is_other():
    for text in ('P=? [ F "goal" & ]', 'P=? [ F "a" & G "b" ]', 'P=? [ F "a" ] ;'):
        assert classify(text).kind == "other"
    assert classify('P=? [ F "a" & (G "b") ]').path.kind == "F"  # LTL as PRISM writes it


def test_target_terms_are_tree_nodes():
    from generator.props.prism_lang import Binary, Ident, Label, Lit

    q = classify('P<0.25 [ F "end" & trust>=4 ]')
    assert q.target_terms() == (Label("end"), Binary(">=", Ident("trust"), Lit(4, "4")))
    assert q.target_conjuncts() == ('"end"', "trust>=4")


def test_one_tokenizer_of_the_property_language():
    # the lexer is generator/props/prism_lexer.py; no other module keeps a token regex or a scanner
    root = Path(__file__).resolve().parents[2] / "generator"
    pattern = re.compile(
        r"^\s*(?:_?TOKENS?\s*=\s*re\.compile|def _?tokens?\(|def _?tokenize\(|def _identifiers\()", re.M
    )
    found = sorted(str(p.relative_to(root)) for p in root.rglob("*.py") if pattern.search(p.read_text()))
    assert found == ["props/prism_lexer.py"]
