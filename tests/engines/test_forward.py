"""The forward engine: on both fatigue representations it gives Storm's values on the
rendered model for every shape it answers (value and threshold forms, trust and fatigue
level conditions), one pass for all of them; anything else, and exact arithmetic, is
UNSUPPORTED and says so."""

from __future__ import annotations

from pathlib import Path

import pytest

from generator.engines.base import UNSUPPORTED
from generator.model.params import DEFAULT_PARAMS
from generator.pipeline.sweep import load_sweep, run_sweep

PROPS = """
"time": R{"time"}=? [ F "end" ];
"c_rate": R{"c_rate"}=? [ F "end" ];
"trust": R{"trust"}=? [ F "end" ];
"fatigue": R{"fatigue"}=? [ F "end" ];
"trust_end": R{"trust_end"}=? [ F "end" ];
"fatigue_end": R{"fatigue_end"}=? [ F "end" ];
"checks": R{"checks"}=? [ F "end" ];
"rexec": R{"rexec"}=? [ F "end" ];
"errors": R{"errors"}=? [ F "end" ];
"ends": P=? [ F "end" ];
"trust_ge4": P=? [ F "end" & trust>=4 ];
"trust_ne6": P=? [ F "end" & trust!=6 ];
"fa_le0": P=? [ F "end" & fa<=0 ];
"fa_eq1": P=? [ F "end" & fa=1 ];
"req_acc": R{"c_rate"}>=0.9 [ F "end" ];
"req_acc_hard": R{"c_rate"}>0.999 [ F "end" ];
"req_trust": P>=0.5 [ F "end" & trust>=4 ];
"rexec_some": P=? [ F ah=3 ];
"bounded": R{"time"}=? [ C<=4 ];
"""
UNANSWERED = {"rexec_some", "bounded"}

SWEEP = """
[sweep]
name = "{name}"
engine = "{engine}"
params = "{params}"
properties = ["{props}"]
exact = {exact}
[grid]
robot = ["high"]
design_mix = [0.3]
x = [0, 1, 2]
p = "design_mix"
[grid.params]
"game.rounds" = [4]
"fatigue.model" = ["{fatigue}"]
"""


def _run(tmp: Path, engine: str, fatigue: str, exact: bool = False) -> dict[tuple[int, str], object]:
    props = tmp / "forward.props"
    props.write_text(PROPS)
    f = tmp / f"{engine}_{fatigue}.toml"
    f.write_text(
        SWEEP.format(
            name=f"{engine}_{fatigue}",
            engine=engine,
            params=DEFAULT_PARAMS,
            props=props,
            fatigue=fatigue,
            exact=str(exact).lower(),
        )
    )
    out = {}
    for rec in run_sweep(load_sweep(f), results=tmp / "res", jobs=1, progress=False):
        assert rec.ok, rec.error
        for r in rec.run.results:
            out[(rec.point.x, r.name)] = r
    return out


@pytest.mark.parametrize("fatigue", ["levels", "spells"])
def test_forward_gives_storms_values(tmp_path, fatigue):
    storm = _run(tmp_path, "storm", fatigue)
    fwd = _run(tmp_path, "forward", fatigue)
    # every property, plus the runner's value form of each of the 3 threshold ones
    assert len(fwd) == 3 * (len(PROPS.strip().splitlines()) + 3)
    for key, r in fwd.items():
        if key[1] in UNANSWERED:
            assert r.error is not None and r.error.startswith(UNSUPPORTED), key
            continue
        s = storm[key]
        assert r.error is None and s.error is None, (key, r.error, s.error)
        if isinstance(s.value, bool):
            assert r.value is s.value, key
        else:
            assert r.value == pytest.approx(s.value, rel=1e-9, abs=1e-12), key
    # the threshold forms are not vacuous here: the hard one holds for some strategy and
    # fails for another (and Storm agreed on each, above)
    hard = {fwd[(x, "req_acc_hard")].value for x in (0, 1, 2)}
    assert hard == {True, False}


def test_exact_sweeps_are_unsupported(tmp_path):
    fwd = _run(tmp_path, "forward", "levels", exact=True)
    assert all(r.error is not None and "exact" in r.error and r.error.startswith(UNSUPPORTED) for r in fwd.values())


def test_a_bound_at_the_value_is_not_decided_in_floating_point(params):
    # at 1 round, no-trust: accuracy = P(correct) of the one round, a number we bound at
    # itself; Storm decides that exactly, floating point must not guess
    from generator.engines.forward import forward_properties  # the pure function under test
    from generator.model.evaluate import evaluate
    from generator.model.game import build_tables
    from generator.model.strategies import strategy
    from generator.props.files import NamedProperty

    tables = build_tables(params.replace("game.rounds", 1), "high")
    ev = evaluate(tables, strategy(tables, "no-trust", 0.5), task_mix=0.5)
    acc = ev.values["accuracy"]
    assert type(acc) is float
    props = [
        NamedProperty("at", f'R{{"c_rate"}}>={acc!r} [ F "end" ]', 1),
        NamedProperty("below", f'R{{"c_rate"}}>={acc - 1e-6!r} [ F "end" ]', 2),
    ]
    at, below = forward_properties(ev, props, 0.0)
    assert at.error is not None and at.error.startswith(UNSUPPORTED) and "too close" in at.error
    assert below.error is None and below.value is True
