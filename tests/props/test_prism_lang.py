"""PRISM's property language: parser precedence (PrismParser.jj), rendering, complements,
and PRISM's RESULT syntax as its test harness reads it (Property.getExpectedResultString,
ResultTesting)."""

from __future__ import annotations

import sys
from fractions import Fraction

import pytest

from generator.props.args_files import parse_args_line
from generator.props.prism_lang import (
    Binary,
    Filter,
    Func,
    PathQuant,
    PrismSyntaxError,
    Query,
    Temporal,
    complemented_query,
    parse_property,
    strip_parens,
    to_text,
)
from generator.props.prism_ast import Ite
from generator.props.prism_lang import parse_property_spans
from generator.props.results import parse_result_value, results_in_comment


def test_temporal_operators_bind_loosest() -> None:
    q = parse_property("P=? [ F s=2|s=4 ]")
    assert isinstance(q, Query) and isinstance(q.path, Temporal) and q.path.op == "F"
    assert isinstance(q.path.right, Binary) and q.path.right.op == "|"  # F (s=2 | s=4)
    u = parse_property("P=? [ s!=1 U<=8 s=3 ]").path
    assert isinstance(u, Temporal) and u.op == "U" and to_text(u.bound.upper) == "8"


def test_arithmetic_precedence_and_implication() -> None:
    e = parse_property("1 - 2 * 3 + 4")
    assert to_text(e) == "1 - 2 * 3 + 4" and isinstance(e, Binary) and e.op == "+"
    imp = parse_property('"init" => P>=1 [ F "stable" ]')
    assert isinstance(imp, Binary) and imp.op == "=>" and isinstance(imp.right, Query) and imp.right.rel == ">="


def test_implication_groups_to_the_right_and_binds_looser_than_iff() -> None:
    # PRISM 4.10 on a 2-state DTMC in s=0 (s=1 false): "s=1 => s=1 => s=1" is true (so it is
    # s=1 => (s=1 => s=1); grouped to the left it is false), and "s=1 => s=1 <=> s=1" is true,
    # as s=1 => (s=1 <=> s=1) (while (s=1 => s=1) <=> s=1 is false).
    chain = parse_property("a => b => c")
    assert isinstance(chain, Binary) and chain.op == "=>" and to_text(chain.left) == "a"
    assert isinstance(chain.right, Binary) and chain.right.op == "=>"
    iff = parse_property("a => b <=> c")
    assert isinstance(iff, Binary) and iff.op == "=>" and isinstance(iff.right, Binary) and iff.right.op == "<=>"


def test_source_spans_give_each_node_as_written() -> None:
    q, spans = parse_property_spans("P>= 0.5 [ F<=N-1 (trust = 3 & (x+1)>2) ]")
    assert isinstance(q, Query) and isinstance(q.path, Temporal) and q.path.bound is not None
    inner = strip_parens(q.path.right)
    assert isinstance(inner, Binary)
    assert [spans.source(n) for n in (q.bound, q.path.bound.upper, q.path.right, inner.left, inner.right)] == [
        "0.5",
        "N-1",
        "(trust = 3 & (x+1)>2)",
        "trust = 3",
        "(x+1)>2",
    ]
    assert spans.source(parse_property("trust = 3")) is None  # another parse's node
    for text in ("a => b", 'filter(max, R{"r"}min=? [ C<=10 {s=0}{max} ], "init")', "P>=1 [ (F<=3 a) U[2,N] !b ]"):
        assert parse_property_spans(text)[0] == parse_property(text)  # the same grammar
    deep = "x=" + "(c ? 1 : " * 70 + "0" + ")" * 70
    node, spans = parse_property_spans(deep)
    assert node == parse_property(deep) and spans.source(node) == deep


def test_queries_filters_and_state_filters() -> None:
    f = parse_property('filter(forall, "init" => P>=1 [ F "stable" ])')
    assert isinstance(f, Filter) and f.op == "forall" and f.states is None
    q = parse_property("Pmax=? [ F t=1 {s=0&t=0}{min}{max} ]")
    assert isinstance(q, Query) and q.rel == "max=?" and q.state_filter is not None
    assert q.state_filter.want_min and q.state_filter.want_max
    r = parse_property('R{"coin"}min=? [ C<=10 ]')
    assert isinstance(r, Query) and r.reward == "coin" and r.rel == "min=?" and r.path.op == "C"
    i = parse_property("R=? [ I=2.5 ]")
    assert i.path.op == "I" and to_text(i.path.bound.lower) == "2.5"
    assert isinstance(parse_property('E [ G F "a" ]'), PathQuant)
    m = parse_property('multi(Pmax=? [ F "a" ], P>=0.3 [ F "b" ])')
    assert isinstance(m, Func) and m.name == "multi" and len(m.args) == 2
    assert isinstance(parse_property("P=? [ F<=T (x=1) ]").path.right, object)  # "F<=T (b)": bound T, then (b)
    assert to_text(parse_property("P=? [ F<=T (x=1) ]").path.bound.upper) == "T"


def test_syntax_errors_have_a_column() -> None:
    with pytest.raises(PrismSyntaxError) as info:
        parse_property('P=? [ F "goal" & ]')
    assert info.value.column == 17


def test_complements_of_g_w_r() -> None:
    # P(G<=k φ) = 1 - P(F<=k ¬φ); min and max swap; bounds flip
    q = complemented_query(parse_property("Pmin=? [ G<=4 s<2 ]"))
    assert q is not None and q.rel == "max=?" and to_text(q) == "Pmax=? [ F<=4 (!(s < 2)) ]"
    b = complemented_query(parse_property("P>=0.5 [ G s<2 ]"))
    assert b is not None and b.rel == "<=" and to_text(b.bound) == "1 - (0.5)"
    w = complemented_query(parse_property("P=? [ a W b ]"))  # ¬(¬b U (¬a ∧ ¬b))
    assert to_text(w.path) == "(!(b)) U (!(a) & !(b))"
    rel = complemented_query(parse_property("P=? [ a R b ]"))  # ¬(¬a U ¬b)
    assert to_text(rel.path) == "(!(a)) U (!(b))"
    assert complemented_query(parse_property("P=? [ F a ]")) is None


# --- RESULT syntax -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "comment, text, kind",
    [
        ("// RESULT: 5/6 = 0.833333", "5/6", "number"),
        ("// RESULT: 1.2 // = 1+(...)", "1.2", "number"),
        ("// RESULT: [2.8496,2.8750] (grid resolution 16)", "[2.8496,2.8750]", "interval"),
        ("// RESULT: 2143152/25054848 ( = 968/3276 * ...)", "2143152/25054848", "number"),
        ("// RESULT: 3+2/5+7+5/7", "3+2/5+7+5/7", "expression"),
        ("// RESULT: ~0.1666", "~0.1666", "number"),
        ("// RESULT: Error:not,observable", "Error:not,observable", "error"),
        ("// RESULT: Error", "Error", "error"),
        ("// RESULT: ?", "?", "unknown"),
        ("// RESULT: Infinity", "Infinity", "infinity"),
        ("// RESULT: NaN", "NaN", "nan"),
        ("// RESULT: false", "false", "bool"),
        ("// expected RESULT (N=2, p=0.5): 1-1/N see above", "1-1/N", "expression"),
    ],
)
def test_result_token_is_the_first_word_after_the_colon(comment: str, text: str, kind: str) -> None:
    [a] = results_in_comment(comment, line=7)
    assert (a.text, a.kind, a.line) == (text, kind, 7)


def test_result_values() -> None:
    assert parse_result_value("3+2/5+7+5/7").resolved({}).number == Fraction(3) + Fraction(2, 5) + 7 + Fraction(5, 7)
    assert parse_result_value("1-1/N").resolved({"N": 4}).number == Fraction(3, 4)
    assert parse_result_value("1-1/N").resolved({}).kind == "invalid"  # unknown constant, as PRISM says
    assert parse_result_value("~0.1666").approximate and parse_result_value("~0.1666").number == Fraction(1666, 10000)
    assert parse_result_value("Error:not observable").error == "not observable"
    [a] = results_in_comment("// RESULT (N=2,p=0.5): 1", line=1)
    assert a.constants == (("N", "2"), ("p", "0.5")) and a.applies_to({"N": 2, "p": Fraction(1, 2)})
    assert not a.applies_to({"N": 3, "p": Fraction(1, 2)})
    assert results_in_comment("// RESULT (N): 1", line=1)[0].kind == "invalid"


def test_args_lines_map_prism_switches() -> None:
    o = parse_args_line("-ctmc -ex -const N=2:4,p=0.5 -exact -epsilon 1e-8 -prop 3", source="f.args:1")
    assert (o.model_type, o.const, o.exact, o.props) == ("ctmc", "N=2:4,p=0.5", True, ("3",))
    assert o.ignored == ("-ex", "-epsilon 1e-8") and o.unsupported is None
    assert parse_args_line("-fair").unsupported and "fairness" in parse_args_line("-fair").unsupported
    assert parse_args_line("-mtbdd").key() == parse_args_line("-ex").key()  # same run


def test_deep_nesting_parses_and_restores_the_recursion_limit() -> None:
    before = sys.getrecursionlimit()
    text = "0"
    for k in range(400):
        text = f"(x={k} ? {k} : {text})"
    node = strip_parens(parse_property(text))
    depth = 0
    while isinstance(node, Ite):
        node = strip_parens(node.other)
        depth += 1
    assert depth == 400
    assert sys.getrecursionlimit() == before


def test_prisms_func_syntax_is_the_function_itself() -> None:
    """PRISM's older ``func(mod, N, 2)`` (prism-examples/mdps/dining_crypt) is ``mod(N, 2)``."""
    from generator.props.prism_lang import Func, Ident, Lit, parse_expression

    assert parse_expression("func(mod, N, 2)") == Func("mod", (Ident("N"), Lit(2, "2")))
