"""Game verdicts (issue 26): decisions on a game whose value is known in closed form, their
error rate over seeds, and byte-identical tables whatever the jobs count."""

from __future__ import annotations

from fractions import Fraction

import pytest

from generator.model.game import build_tables
from generator.model.params import DEFAULT_PARAMS
from generator.model.strategies import strategy
from generator.pipeline.game_verdicts import GameTask, check_point, game_verdicts, write_game_tables
from generator.pipeline.sweep import load_sweep, params_for, points

SWEEP = """
[sweep]
name = "smc"
engine = "forward"
params = "{params}"
properties = ["requirements.props"]
[grid]
robot = ["high"]
design_mix = [0.5]
x = [1, 2]
p = [0.5]
[grid.params]
"game.rounds" = [{rounds}]
"""


def _spec(tmp_path, rounds):
    f = tmp_path / f"smc{rounds}.toml"
    f.write_text(SWEEP.format(params=DEFAULT_PARAMS, rounds=rounds))
    return load_sweep(f)


def test_one_round_game_decisions_and_error_rate(tmp_path, forward):
    """One round: the initial belief's mean (4.0) is the initial grid estimate, fatigue starts
    at 0, so the game's round equals the finite model's and the forward propagation of
    conftest (independent of the simulator) gives the exact efficiency E[time] and P(trust >= 4).
    Bounds 10 % (efficiency) or 0.05 (probability) inside / outside the value must PASS /
    FAIL; over 25 seeds each, the wrong
    decisions stay within what alpha = beta = 0.01 allows (<= 2 of 25 at the 99.8 % level)."""
    spec = _spec(tmp_path, 1)
    pt = next(iter(points(spec)))
    tables = build_tables(params_for(spec, pt), pt.robot)
    exact = forward(tables, strategy(tables, pt.strategy, pt.design_mix), Fraction(1, 2))
    eff = float(exact["time"])
    trust4 = float(sum(exact["trust_end_dist"][3:]))
    assert 0.1 < trust4 < 0.9 and eff > 0
    reqs = (
        ("eff_in", f'R{{"time"}}>={eff * 0.9:.6f} [ F "end" ]'),
        ("eff_out", f'R{{"time"}}>={eff * 1.1:.6f} [ F "end" ]'),
        ("trust_in", f'P<={trust4 + 0.05:.6f} [ F "end" & trust>=4 ]'),
        ("trust_out", f'P>={trust4 + 0.05:.6f} [ F "end" & trust>=4 ]'),
    )
    expected = {"eff_in": "PASS", "eff_out": "FAIL", "trust_in": "PASS", "trust_out": "FAIL"}
    wrong = {n: 0 for n in expected}
    right = {n: 0 for n in expected}
    for seed in range(25):
        for v in check_point(spec, GameTask(pt, reqs, seed=seed)):
            e = v.evidence
            wrong[v.requirement] += e.status in ("PASS", "FAIL") and e.status != expected[v.requirement]
            right[v.requirement] += e.status == expected[v.requirement]
            value = eff if v.requirement.startswith("eff") else trust4
            if e.status == expected[v.requirement]:
                assert e.lower - 1e-12 <= value <= e.upper + 1e-12 or e.paths < 2000
    assert all(w <= 2 for w in wrong.values()), wrong
    assert all(r >= 23 for r in right.values()), right  # and it does decide


def test_tables_are_byte_identical_whatever_the_jobs(tmp_path):
    spec = _spec(tmp_path, 3)
    reqs = (
        ("acc", 'R{"c_rate"}>=0.9 [ F "end" ]'),
        ("fat", 'R{"fatigue"}<=0.4 [ F "end" ]'),
        ("trust", 'P>=0.5 [ F "end" & trust>=4 ]'),
        ("g", "P>=0.5 [ G trust>=2 ]"),
    )
    tasks = [GameTask(pt, reqs) for pt in points(spec)]
    params = params_for(spec, tasks[0].point)
    texts = []
    for run, jobs in (("a", 1), ("b", 2), ("c", 2)):
        vs = game_verdicts(spec, tasks, jobs=jobs)
        files = write_game_tables(vs, tmp_path / run, params)
        texts.append(tuple(f.read_bytes() for f in files))
    assert texts[0] == texts[1] == texts[2]
    statuses = {v.requirement: v.evidence.status for v in vs}
    assert statuses["g"] == "UNSUPPORTED"
    assert "final state only" in next(v.evidence.reason for v in vs if v.requirement == "g")
    assert {statuses["acc"], statuses["fat"], statuses["trust"]} <= {"PASS", "FAIL", "UNDECIDED"}


def test_dask_gives_the_same_table(tmp_path):
    pytest.importorskip("distributed")
    spec = _spec(tmp_path, 3)
    reqs = (("acc", 'R{"c_rate"}>=0.9 [ F "end" ]'), ("trust", 'P>=0.5 [ F "end" & trust>=4 ]'))
    tasks = [GameTask(pt, reqs) for pt in points(spec)]
    params = params_for(spec, tasks[0].point)
    local = write_game_tables(game_verdicts(spec, tasks, jobs=1), tmp_path / "l", params)
    dask = write_game_tables(game_verdicts(spec, tasks, executor="dask", jobs=2), tmp_path / "d", params)
    assert [f.read_bytes() for f in local] == [f.read_bytes() for f in dask]
