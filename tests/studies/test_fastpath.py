"""The studies' compact fast path: translated properties are answered on the compact form
(values checked against the independent forward propagation of conftest.py), and an
untranslatable property is an error in its own result -- never a value from the wrong model."""

from __future__ import annotations

import pytest

pytest.importorskip("stormpy")

from generator.engines.storm import StormEngine  # noqa: E402
from generator.errors import EngineError  # noqa: E402
from generator.model.game import build_tables  # noqa: E402
from generator.model.strategies import multi_round  # noqa: E402
from generator.props.files import NamedProperty  # noqa: E402
from generator.render.prism import COMPACT, horizon_steps, render_model  # noqa: E402
from generator.engines.prism import PrismEngine  # noqa: E402
from generator.studies.fastpath import (
    NO_TRANSLATION,
    QUALITATIVE_ON_FULL,
    check_compact_only,  # noqa: E402
    compact_text,
)


@pytest.fixture(scope="module")
def two_rounds(params, tmp_path_factory):
    d = tmp_path_factory.mktemp("fastpath")
    tables = build_tables(params.replace("game.rounds", 2), "high")
    full = render_model(tables, "dtmc", 0.5, d)  # rendered, never written: it must not be built
    comp = render_model(tables, COMPACT, 0.5, d)
    comp.path.write_text(comp.text)
    return tables, full, comp, horizon_steps(2)


def test_untranslatable_is_an_error_not_a_compact_value(two_rounds, forward):
    tables, full, comp, k = two_rounds
    props = [
        NamedProperty(name="eff", text='R{"time"}=? [ F "end" ]', line=1),
        # a reward to a target not reached on every path: outside the compact fragment
        NamedProperty(name="cum", text='R{"time"}=? [ F ah=3 ]', line=2),
        NamedProperty(name="acc", text='R{"c_rate"}=? [ F "end" ]', line=3),
    ]
    run = check_compact_only(
        StormEngine(), full=full, compact_path=comp.path, horizon=k, properties=props, constants={"x": 2, "p": 0.5}
    )
    assert [r.name for r in run.results] == ["eff", "cum", "acc"]
    assert not full.path.exists()
    ref = forward(tables, multi_round(tables, 0.5), "0.5")
    assert run.result("eff").value == pytest.approx(float(ref["time"]), abs=1e-9)
    assert run.result("acc").value == pytest.approx(float(ref["c_rate"]), abs=1e-9)
    cum = run.result("cum")
    assert cum.value is None and cum.error == NO_TRANSLATION


def test_nothing_translatable_and_compact_text(two_rounds):
    _, full, comp, k = two_rounds
    with pytest.raises(EngineError, match="no exact compact-form translation"):
        check_compact_only(
            StormEngine(),
            full=full,
            compact_path=comp.path,
            horizon=k,
            properties=[NamedProperty(name="r", text='R{"time"}=? [ F ah=3 ]', line=1)],
            constants={"x": 2, "p": 0.5},
        )
    assert compact_text('R{"time"}=? [ F "end" ]', k, full.text) == f'R{{"time"}}=? [ C<={k} ]'
    with pytest.raises(EngineError):
        compact_text('R{"time"}=? [ F ah=3 ]', k, full.text)


def test_globally_is_checked_as_the_complement_the_runner_uses(two_rounds):
    """G phi is answered as 1 - P[F !phi] on the compact form, as check_with_compact does
    (bench's and the studies' fast path once refused it): the value equals that complement."""
    _, full, comp, k = two_rounds
    props = [
        NamedProperty(name="never", text="P=? [ G !(ah=3) ]", line=1),
        NamedProperty(name="ever", text="P=? [ F ah=3 ]", line=2),
    ]
    run = check_compact_only(
        StormEngine(), full=full, compact_path=comp.path, horizon=k, properties=props, constants={"x": 2, "p": 0.5}
    )
    never, ever = run.result("never"), run.result("ever")
    assert never.error is None and ever.error is None
    assert 0 < ever.value < 1
    assert never.value == pytest.approx(1 - ever.value, abs=1e-12)
    assert compact_text("P=? [ G !(ah=3) ]", k, full.text).startswith("P=? [")


def test_a_bound_of_0_or_1_on_the_fast_path(two_rounds):
    """Storm decides it on the compact form by graph analysis (every path reaches "end": true);
    an engine that would compare the step-bounded float with 1 (PRISM) gets an error in its
    place, since the studies never build the full model."""
    _, full, comp, k = two_rounds
    props = [
        NamedProperty(name="sure", text='P>=1 [ F "end" ]', line=1),
        NamedProperty(name="value", text='P=? [ F "end" ]', line=2),
    ]
    run = check_compact_only(
        StormEngine(), full=full, compact_path=comp.path, horizon=k, properties=props, constants={"x": 2, "p": 0.5}
    )
    assert run.result("sure").value is True and "graph analysis" in run.result("sure").note
    prism = PrismEngine()
    if not prism.available():
        pytest.skip("PRISM not installed (set PRISM=)")
    run = check_compact_only(
        prism, full=full, compact_path=comp.path, horizon=k, properties=props, constants={"x": 2, "p": 0.5}
    )
    assert run.result("sure").error == QUALITATIVE_ON_FULL
    assert run.result("value").value == pytest.approx(1.0, abs=1e-12)
    assert not full.path.exists()
