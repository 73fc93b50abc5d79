"""The statistical engine: on configurations small enough to build, the exact value lies
inside the estimate's confidence interval; unsupported queries say so."""

from __future__ import annotations

import json
from pathlib import Path


from generator.model.params import DEFAULT_PARAMS
from generator.pipeline.sweep import load_sweep, run_sweep

SWEEP = """
[sweep]
name = "{name}"
engine = "{engine}"
paths = 40000
seed = 5
params = "{params}"
properties = ["efficiency.props", "accuracy.props", "trust.props", "fatigue.props"]
[grid]
robot = ["high"]
design_mix = [0.5]
x = [0, 2]
p = [0.5]
[grid.params]
"game.rounds" = [3]
"""


def _run(tmp: Path, engine: str):
    f = tmp / f"{engine}.toml"
    f.write_text(SWEEP.format(name=engine, engine=engine, params=DEFAULT_PARAMS))
    return [r.to_json() for r in run_sweep(load_sweep(f), results=tmp / "res", jobs=1, progress=False)]


def test_exact_values_lie_in_the_simulation_intervals(tmp_path):
    exact = _run(tmp_path, "storm")
    est = _run(tmp_path, "sim")
    assert all(r["status"] == "ok" for r in exact + est)
    checked = 0
    misses = []
    for a, b in zip(exact, est):
        assert a["point"] == b["point"]
        ex = {r["name"]: r for r in a["runs"][0]["results"]}
        for r in b["runs"][0]["results"]:
            if r["error"] or r["name"].endswith("__value"):
                continue
            assert r["kind"] == "estimate" and r["lower"] <= r["value"] <= r["upper"]
            v = ex[r["name"]]["value"]
            checked += 1
            # 95 % intervals: a few of ~50 may miss by chance; a systematic error misses many
            if not (r["lower"] - 1e-9 <= v <= r["upper"] + 1e-9):
                misses.append((r["name"], v, r["lower"], r["upper"]))
    assert checked >= 40
    assert len(misses) <= max(3, checked // 10), misses


def test_unsupported_queries_are_reported(tmp_path):
    props = tmp_path / "odd.props"
    props.write_text('"odd": P=? [ F trust=1 ];\n')
    f = tmp_path / "s.toml"
    f.write_text(
        SWEEP.format(name="odd", engine="sim", params=DEFAULT_PARAMS).replace(
            '["efficiency.props", "accuracy.props", "trust.props", "fatigue.props"]', json.dumps([str(props)])
        )
    )
    rec = run_sweep(load_sweep(f), results=tmp_path / "r", jobs=1, progress=False)[0]
    assert rec.run.engine == "sim" and rec.run.results[0].error.startswith("UNSUPPORTED")
