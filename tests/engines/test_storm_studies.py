"""StormEngine's two study methods: the value of properties under an MDP's optimal
scheduler, and one POMDP belief bound. Expected values derived by hand in the corpus files
(tests/corpus_beyond/toy_multi.nm, toy_tiger.pomdp)."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("stormpy")

from generator.engines.storm import POMDP_METHODS, StormEngine  # noqa: E402
from generator.errors import EngineError  # noqa: E402
from generator.props.files import NamedProperty  # noqa: E402

CORPUS = Path(__file__).resolve().parents[1] / "corpus_beyond"
CHAIN = Path(__file__).resolve().parents[1] / "corpus" / "chain3.pm"


def _p(name: str, text: str) -> NamedProperty:
    return NamedProperty(name=name, text=text, line=1)


def test_values_under_the_optimal_scheduler():
    # toy_multi.nm: max gain is fast then skip (10 + 0.2 * 3 = 10.6), whose accuracy is 0.8
    run = StormEngine().check_under_scheduler(
        model=CORPUS / "toy_multi.nm",
        constants={},
        optimise=_p("gain", 'R{"gain"}max=? [ F "end" ]'),
        evaluate=[_p("acc", 'R{"acc"}=? [ F "end" ]'), _p("bad", 'R{"nope"}=? [ F "end" ]')],
    )
    assert run.result("gain").value == pytest.approx(10.6, abs=1e-12)
    assert run.result("acc").value == pytest.approx(0.8, abs=1e-12)
    assert run.result("acc").note == "under the optimal scheduler of gain"
    assert run.result("bad").value is None and "unknown reward structure" in run.result("bad").error


def test_scheduler_needs_an_mdp():
    with pytest.raises(EngineError, match="needs an MDP"):
        StormEngine().check_under_scheduler(model=CHAIN, constants={"p": 0.5}, optimise=_p("t", "P=? [ F true ]"))


@pytest.mark.parametrize("method, bound", [("unfolding", "lower"), ("discretization", "upper")])
def test_pomdp_bound_sides(method, bound):
    # listen three times, open the majority door: 10 * (0.85^3 + 3 * 0.85^2 * 0.15)
    opt = 10 * (0.85**3 + 3 * 0.85**2 * 0.15)
    b = StormEngine(pomdp_resolution=2).pomdp_bound(
        model=CORPUS / "toy_tiger.pomdp", constants={}, prop=_p("t", 'R{"prize"}max=? [ F "done" ]'), method=method
    )
    assert b.bound == bound and b.method in POMDP_METHODS
    assert (b.value >= opt - 1e-9) if bound == "upper" else (b.value == pytest.approx(opt, abs=1e-9))
    assert b.setting.startswith("unfolding, <= 20000" if method == "unfolding" else "discretisation, resolution 2")


def test_pomdp_bound_errors():
    e = StormEngine()
    with pytest.raises(EngineError, match="unknown POMDP method"):
        e.pomdp_bound(
            model=CORPUS / "toy_tiger.pomdp", constants={}, prop=_p("t", 'R{"prize"}max=? [ F "done" ]'), method="grid"
        )
    with pytest.raises(EngineError, match="unknown reward"):
        e.pomdp_bound(
            model=CORPUS / "toy_tiger.pomdp",
            constants={},
            prop=_p("t", 'R{"nope"}max=? [ F "done" ]'),
            method="unfolding",
        )
