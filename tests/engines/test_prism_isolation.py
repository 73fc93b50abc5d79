"""One property that stops PRISM (exit 1) does not stop the others: the engine re-runs the
unfinished ones one by one and the culprit gets PRISM's message. A stand-in PRISM
(tests/conftest.py ``fake_prism``) exits 1 whenever the culprit is in its property file;
with the real PRISM (skipped without it), a property with a PRISM syntax error does the same."""

from __future__ import annotations

from dataclasses import replace
from fractions import Fraction
from pathlib import Path

import pytest

from generator.engines.prism import PrismEngine, PrismRunError
from generator.props.files import read_properties

CORPUS = Path(__file__).resolve().parents[1] / "corpus"
SYNTAX = 'Syntax error (">=", line 1, column 5).'


def _props(*names: str):
    base = read_properties(path=CORPUS / "chain3.props")[0]
    return [replace(base, name=n, text=f'P=? [ F<={k} "goal" ]') for k, n in enumerate(names, start=1)]


def test_a_property_that_makes_prism_exit_1_is_its_own_error(fake_prism):
    fake_prism({"a": "0.25", "bad": f"FATAL: {SYNTAX}", "c": "0.375"})
    run = PrismEngine().check(
        model=CORPUS / "chain3.pm", properties=_props("a", "bad", "c"), constants={"p": Fraction(1, 2)}
    )
    r = {x.name: x for x in run.results}
    assert (r["a"].value, r["c"].value) == (0.25, 0.375)
    assert r["bad"].value is None and r["bad"].error == SYNTAX
    assert any("re-run one by one" in n for n in run.notes)


def test_a_failure_every_property_shares_is_the_runs_error(fake_prism):
    fake_prism({"*": 'FATAL: Undefined constant "q" must be defined'})
    with pytest.raises(PrismRunError, match='exit 1.*Undefined constant "q"') as info:
        PrismEngine().check(model=CORPUS / "chain3.pm", properties=_props("a", "b"), constants={"p": 0.5})
    assert info.value.returncode == 1 and info.value.command and "Undefined constant" in info.value.stdout


def test_real_prism_syntax_error_in_one_property_keeps_the_others():
    prism = PrismEngine()
    if not prism.available():
        pytest.skip(f"prism unavailable: {prism.unavailable_reason()}")
    good = _props("a", "c")
    bad = replace(good[0], name="bad", text='P=? [ F "goal" ]]')
    run = prism.check(model=CORPUS / "chain3.pm", properties=[good[0], bad, good[1]], constants={"p": Fraction(1, 2)})
    r = {x.name: x for x in run.results}
    assert r["a"].value == pytest.approx(0.0, abs=1e-12)  # F<=1 goal from s0: needs two steps
    assert r["c"].value == pytest.approx(0.25, abs=1e-12)  # F<=2: p^2
    assert r["bad"].value is None and "Syntax error" in r["bad"].error
