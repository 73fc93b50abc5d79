"""inline_formulas: a property file's formula declarations substituted into the property and
its labels for PRISM, which has no formula declaration in a property file."""

from __future__ import annotations

from pathlib import Path

from generator.props.files import inline_formulas, read_properties

CORPUS = Path(__file__).resolve().parents[1] / "corpus"


def test_formulas_are_inlined_in_parentheses_and_dropped():
    moved, done = read_properties(path=CORPUS / "chain3_formula.props")
    done2 = inline_formulas(done)
    assert done2.text == "P=? [ F<=2 ((s>0) & s=2) ]"  # done = forward & s=2, forward = s>0
    assert [d.kind for d in done2.declarations] == ["label"]
    moved2 = inline_formulas(moved)
    assert moved2.text == moved.text  # the formula is in the label, not the text
    [label] = moved2.declarations
    assert label.raw == 'label "ahead" = (s>0);' and label.value == "(s>0)"


def test_a_property_without_formulas_is_unchanged():
    for p in read_properties(path=CORPUS / "chain3_decl.props"):
        assert inline_formulas(p) is p
