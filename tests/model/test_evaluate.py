"""The forward evaluator (model/evaluate.py) computes the finite DTMC's numbers: it agrees
with Storm on the rendered full DTMC, for both fatigue representations, and with the
test suite's independent `propagate` on the level chain."""

from __future__ import annotations

from pathlib import Path

import pytest

stormpy = pytest.importorskip("stormpy")

from conftest import propagate  # noqa: E402
from generator.model.evaluate import evaluate  # noqa: E402
from generator.model.game import build_tables  # noqa: E402
from generator.model.strategies import MODELS, strategy  # noqa: E402
from generator.render.prism import render_model  # noqa: E402

stormpy.developer.set_log_level(stormpy.developer.LogLevel.OFF)
QUERIES = {
    "efficiency": 'R{"time"}=? [ F "end" ]',
    "accuracy": 'R{"c_rate"}=? [ F "end" ]',
    "trust_end": 'R{"trust_end"}=? [ F "end" ]',
    "trust_mean": 'R{"trust"}=? [ F "end" ]',
    "fatigue_end": 'R{"fatigue_end"}=? [ F "end" ]',
    "fatigue_mean": 'R{"fatigue"}=? [ F "end" ]',
    "checks": 'R{"checks"}=? [ F "end" ]',
    "rexec": 'R{"rexec"}=? [ F "end" ]',
    "errors": 'R{"errors"}=? [ F "end" ]',
    "fa1": 'P=? [ F "end" & fa=1 ]',
}


def storm_values(path: Path, consts: dict) -> dict[str, float]:
    prog = stormpy.parse_prism_program(str(path))
    prog, _ = stormpy.instantiate_constants(prog, consts)
    props = stormpy.parse_properties(";\n".join(QUERIES.values()), prog)
    model = stormpy.build_model(prog, props)
    init = model.initial_states[0]
    return {
        k: stormpy.model_checking(model, p, only_initial_states=True).get_value(init) for k, p in zip(QUERIES, props)
    }


@pytest.mark.parametrize("representation", ["levels", "spells"])
def test_evaluate_equals_storm_on_the_full_dtmc(params, tmp_path, representation):
    p = params.replace("game.rounds", 4).replace("fatigue.model", representation)
    tables = build_tables(p, "high")
    m = render_model(tables, "dtmc", 0.5, tmp_path)
    m.path.write_text(m.text)
    for x, model in enumerate(MODELS):
        ev = evaluate(tables, strategy(tables, model, 0.5), task_mix=0.5)
        sv = storm_values(m.path, {"x": x, "p": 0.5})
        for k in ev.values:
            assert ev.values[k] == pytest.approx(sv[k], rel=1e-9, abs=1e-9), (model, k)
        assert ev.fatigue_end_distribution[1] == pytest.approx(sv["fa1"], abs=1e-9)


def test_evaluate_equals_the_independent_propagation(params):
    tables = build_tables(params.replace("game.rounds", 6), "low")
    table = strategy(tables, "multi-round", 0.3)
    ev = evaluate(tables, table, task_mix=0.3)
    ref = propagate(tables, table, 0.3, exact=False)
    for ours, theirs in (
        ("efficiency", "time"),
        ("accuracy", "c_rate"),
        ("trust_end", "trust_end"),
        ("trust_mean", "trust_mean"),
        ("fatigue_end", "fatigue_end"),
        ("fatigue_mean", "fatigue_mean"),
    ):
        assert ev.values[ours] == pytest.approx(float(ref[theirs]), rel=1e-9), ours
