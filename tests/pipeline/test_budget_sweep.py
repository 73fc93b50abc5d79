"""The time budget in a sweep: ``[sweep] budget`` (validated), ``--budget`` on the command
line, timed-out results in the record, and a rerun recomputes a timed-out point."""

from __future__ import annotations

import dataclasses
import json

import pytest

from generator.errors import SweepError
from generator.model.params import DEFAULT_PARAMS
from generator.pipeline.sweep import load_sweep, run_sweep
from generator.tolerances import ENGINE_TIME_BUDGET

SWEEP = """
[sweep]
name = "b"
engine = "storm"
params = "{params}"
properties = ["{props}"]
{budget}
[grid]
robot = ["high"]
design_mix = [0.5]
x = [1]
p = [0.5]
[grid.params]
"game.rounds" = [2]
"""


# outside the compact fragment (LTL): checked by Storm one property at a time on the full
# model, where the budget is checked between properties
PROPS = '"a": P=? [ G F trust>=6 ];\n"b": P=? [ F G trust>=6 ];\n'


def _sweep(tmp_path, budget=""):
    props = tmp_path / "b.props"
    props.write_text(PROPS)
    f = tmp_path / "b.toml"
    f.write_text(SWEEP.format(params=DEFAULT_PARAMS, budget=budget, props=props))
    return f


def test_budget_key_default_and_validation(tmp_path):
    assert load_sweep(_sweep(tmp_path)).budget == ENGINE_TIME_BUDGET == 120.0
    assert load_sweep(_sweep(tmp_path, "budget = 7.5")).budget == 7.5
    for bad in ("budget = 0", "budget = -3", 'budget = "1 min"', "budget = true"):
        with pytest.raises(SweepError, match=r"b\.toml: key 'sweep\.budget': expected seconds > 0"):
            load_sweep(_sweep(tmp_path, bad))


def test_timed_out_point_is_recorded_and_recomputed_on_rerun(tmp_path):
    spec = dataclasses.replace(load_sweep(_sweep(tmp_path)), budget=1e-9)
    res = tmp_path / "res"
    (rec,) = run_sweep(spec, results=res, jobs=1, progress=False)
    results = [r for run in rec.runs for r in run.results]
    assert results[0].ok and any(r.timed_out for r in results)
    on_disk = json.loads(next((res / "records" / "b").glob("*.json")).read_text())
    assert any(r["timed_out"] for run in on_disk["runs"] for r in run["results"])
    # the same sweep with the default budget does not reuse the timed-out record
    (again,) = run_sweep(dataclasses.replace(spec, budget=ENGINE_TIME_BUDGET), results=res, jobs=1, progress=False)
    assert not again.cached
    assert not any(r.timed_out for run in again.runs for r in run.results)
    (third,) = run_sweep(spec, results=res, jobs=1, progress=False)
    assert third.cached  # a finished record is reused whatever the budget
