"""The library shapes that sim and forward answer (generator/engines/shapes.py), read off
the property's tree: the expected readings are the PRISM grammar's, by hand."""

from __future__ import annotations

import pytest

from generator.engines.shapes import end_query, level_atom, level_condition
from generator.props.pctl import classify


@pytest.mark.parametrize(
    "text, kind, atom",
    [
        ('P=? [ F "end" & trust>=4 ]', "P", ("trust", ">=", 4)),
        ('P<0.25 [ F "end" & fa = 3 ]', "P", ("fa", "=", 3)),
        ('P=? [ F "end" & trust!=7 ]', "P", ("trust", "!=", 7)),
        ('P=? [ F "end" & (trust=1) ]', "P", None),  # parenthesised: not the library's shape
        ('P=? [ F "end" & est=1 ]', "P", None),  # not a level variable
        ('P=? [ F "end" & trust=1 & fa=2 ]', "P", None),  # two conditions
        ('P=? [ F "end" & 4<=trust ]', "P", None),  # the library writes the variable first
    ],
)
def test_level_atoms(text, kind, atom):
    rest = end_query(classify(text), kind)
    assert rest is not None and level_atom(rest) == atom
    cond = level_condition(rest)
    assert (cond is None) == (atom is None)
    if cond is not None:
        var, holds = cond
        assert var == atom[0] and [v for v in range(1, 8) if holds(v)] == [
            v for v in range(1, 8) if eval(f"v {'==' if atom[1] == '=' else atom[1]} {atom[2]}")
        ]


@pytest.mark.parametrize(
    "text, kind, rest",
    [
        ('R{"time"}=? [ F "end" ]', "R", 0),
        ('P=? [ F "end" ]', "P", 0),
        ('P=? [ F<=3 "end" ]', "P", None),  # bounded: not an end-of-game query
        ('Pmax=? [ F "end" ]', "P", None),  # an optimum, not the chain's value
        ('P=? [ F trust=1 & "end" ]', "P", None),  # "end" must come first
        ('P=? [ F "end" | trust=1 ]', "P", None),  # | is not a conjunction
    ],
)
def test_end_queries(text, kind, rest):
    got = end_query(classify(text), kind)
    assert (got if got is None else len(got)) == rest
