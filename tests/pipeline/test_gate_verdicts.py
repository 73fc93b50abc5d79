"""The gate fails closed (issue 25, the verdict half) on a tiny sweep (2 rounds, high robot,
design mix 0.5, three strategies):

* a broken requirement (syntax error, unknown label / reward / variable, a bound that is an
  undefined constant) is one ERROR verdict naming file:line, listed first in the report,
  and verify exits 1;
* a sweep naming an unknown robot, an unknown parameter or a broken property fails before
  its first point (no record is written); a property that errors while the sweep runs is
  on its summary line, the exit code and the tables (ERROR, not an empty cell);
* a margin inside the measured approximation error is INCONCLUSIVE (a pass and a fail),
  so is an engine result out of its time budget; accepting it is explicit.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pandas as pd
import pytest

from generator.cli.main import main
from generator.engines.base import timed_out_result
from generator.model.params import DEFAULT_PARAMS
from generator.pipeline.gate import GatedVerdict
from generator.pipeline.verdicts import ACCEPT_FLAG, ApproximationError, approximation_from, evaluate
from generator.pipeline.verify import verify
from generator.props.files import read_properties
from generator.props.layers import GameEvidence
from generator.props.requirements import read_requirement_file

SWEEP = """
[sweep]
name = "{name}"
engine = "storm"
params = "{params}"
properties = [{props}]
[grid]
robot = [{robots}]
design_mix = [0.5]
x = [0, 1, 2]
p = "design_mix"
[grid.params]
{extra}"game.rounds" = [2]
"""

REQ = """// RATIONALE: accuracy of the test
"req_ok": R{"c_rate"}>=0.9 [ F "end" ];
"req_tight": R{"c_rate"}>=0.999 [ F "end" ];
"req_syntax": P>=0.5 [ F (fa>=8 ];
"req_label": P>=0.5 [ F "nolabel" ];
"req_reward": R{"nore"}>=0.5 [ F "end" ];
"req_variable": P>=0.5 [ F zzz>=3 ];
"req_constant": P>=K [ F "end" ];
"""
BROKEN = {
    "req_syntax": (4, "syntax error: expecting ')', found ']'"),
    "req_label": (5, 'unknown label "nolabel"'),
    "req_reward": (6, 'unknown reward structure "nore"'),
    "req_variable": (7, "unknown identifier 'zzz'"),
    "req_constant": (8, "the bound 'K' is not a number"),
}


def _sweep(tmp: Path, name: str, props: str = '"accuracy.props"', robots: str = '"high"', extra: str = "") -> Path:
    f = tmp / f"{name}.toml"
    f.write_text(SWEEP.format(name=name, params=DEFAULT_PARAMS, props=props, robots=robots, extra=extra))
    return f


@pytest.fixture(scope="module")
def broken(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("gate")
    req = tmp / "requirements.props"
    req.write_text(REQ)
    res = verify(
        results=tmp / "results",
        jobs=1,
        sweep_file=_sweep(tmp, "tiny"),
        requirements_file=req,
        goldens=False,
        belief=False,
        progress=False,
        pdf=False,
        figures=False,
    )
    return res, req, tmp / "results"


def test_each_broken_requirement_is_one_error_verdict_with_file_line(broken):
    res, req, _ = broken
    assert res.exit_code == 1
    errors = {v.requirement.name: v for v in res.verdicts if v.status == "ERROR"}
    assert set(errors) == set(BROKEN)
    for name, (line, words) in BROKEN.items():
        msg = errors[name].message()
        assert msg.startswith(f"ERROR {req}:{line}"), msg
        assert words in msg
        assert errors[name].point is None  # one verdict, not one per point
    assert res.counts()["ERROR"] == 5
    assert [v.status for v in res.verdicts if v.requirement.name == "req_ok"] == ["PASS"] * 3


def test_the_report_lists_the_errors_first(broken):
    res, req, results = broken
    md = (results / "report" / "report.md").read_text()
    assert md.startswith("# ") and "**FAIL**: 4 passed, 2 failed" in md and ", 5 errors," in md
    errors = md.index("## Errors: what could not be checked")
    assert errors < md.index("## Document control") < md.index("## Requirement verdicts")
    block = md[errors : md.index("## Document control")]
    for name, (line, _) in BROKEN.items():
        assert f"{req}:{line}" in block and name in block
    assert res.report.verdict == "FAIL"


def test_a_sweep_naming_an_unknown_robot_fails_before_any_point(tmp_path, capsys):
    sweep = _sweep(tmp_path, "robots", robots='"high", "medium"')
    assert main(["sweep", str(sweep), "--results", str(tmp_path / "out"), "--jobs", "1"]) == 2
    err = capsys.readouterr().err
    assert f"{sweep}: key 'grid.robot': unknown robot 'medium'; paper.toml defines high, low" in err
    assert not list((tmp_path / "out").rglob("*.json"))  # not one point ran


def test_an_unknown_parameter_and_a_broken_property_fail_before_any_point(tmp_path, capsys):
    sweep = _sweep(tmp_path, "keys", extra='"fatigue.k_wrk" = [0.2]\n')
    assert main(["sweep", str(sweep), "--results", str(tmp_path / "out"), "--jobs", "1"]) == 2
    assert "key 'grid.params.\"fatigue.k_wrk\"'" in capsys.readouterr().err
    props = tmp_path / "mine.props"
    props.write_text('"eff": R{"time"}=? [ F "end" ];\n"bad": P=? [ F "nolabel" ];\n')
    sweep = _sweep(tmp_path, "props", props=f'"{props}"')
    assert main(["sweep", str(sweep), "--results", str(tmp_path / "out"), "--jobs", "1"]) == 2
    err = capsys.readouterr().err
    assert f"key 'sweep.properties': {props}:2: bad: unknown label \"nolabel\"" in err
    assert not list((tmp_path / "out").rglob("*.json"))


def test_a_property_that_errors_while_running_fails_the_sweep_and_shows_error(tmp_path, capsys):
    props = tmp_path / "typed.props"  # parses and names only the model's things, but
    props.write_text('"eff": R{"time"}=? [ F "end" ];\n"ty": P=? [ F fa ];\n')  # fa is an int
    sweep = _sweep(tmp_path, "typed", props=f'"{props}"')
    out = tmp_path / "out"
    assert main(["sweep", str(sweep), "--results", str(out), "--jobs", "1"]) == 1
    text = capsys.readouterr().out
    assert "3 points (0 cached, 0 failed, 1 property errored at 3 points)" in text
    assert "ERROR property ty at 3 point(s)" in text
    metrics = pd.read_csv(out / "tables" / "metrics.csv")
    assert list(metrics["ty"]) == ["ERROR"] * 3
    assert metrics["eff"].notna().all()
    assert len(list((out / "records" / "typed").glob("*.json"))) == 3  # records stay


# ---- INCONCLUSIVE -------------------------------------------------------------------------


def _plain(records):
    """The records as points of the sweep's own parameter file: the approximation table is
    computed at the parameter file's values, so a point with overrides has no measured error
    (approximation_from returns None for it); the 2-round records stand in for such points."""
    return [dataclasses.replace(r, point=dataclasses.replace(r.point, overrides=())) for r in records]


def _ok_requirements(req: Path):
    return [r for r in read_requirement_file(req).requirements if r.name not in BROKEN]


def _rows(records, errors: dict[int, float]) -> list[dict]:
    """Approximation-table rows for the metric 'accuracy' at each record's point: the game
    lies errors[x] below the model, with a 95 % half-width of a tenth of that."""
    return [
        {
            "robot": r.point.robot,
            "strategy": r.point.strategy,
            "p": r.point.p,
            "metric": "accuracy",
            "diff": errors[r.point.x] * 0.9,
            "ci95": errors[r.point.x] * 0.1,
        }
        for r in records
    ]


def test_a_margin_inside_the_measured_error_is_inconclusive_pass_or_fail(broken):
    res, req, _ = broken
    reqs, records = _ok_requirements(req), _plain(res.records)
    assert (
        evaluate(reqs, res.records, approximation_from(_rows(records, {x: 1.0 for x in range(3)})))[0].approximation
        is None
    )  # overrides: not the table's point
    plain = {(v.requirement.name, v.point.x): v for v in evaluate(reqs, records)}
    ok_margin = {x: plain[("req_ok", x)].margin for x in range(3)}
    assert all(m > 0 for m in ok_margin.values())
    # x=0: error 1.5 x the margin (inside); x=1, x=2: half the margin (outside)
    errors = {0: 1.5 * ok_margin[0], 1: 0.5 * ok_margin[1], 2: 0.5 * ok_margin[2]}
    got = {
        (v.requirement.name, v.point.x): v for v in evaluate(reqs, records, approximation_from(_rows(records, errors)))
    }
    assert got[("req_ok", 0)].status == "INCONCLUSIVE"
    assert got[("req_ok", 0)].approximation.bound == pytest.approx(errors[0])
    assert "within the measured approximation error of accuracy" in got[("req_ok", 0)].reason
    assert got[("req_ok", 1)].status == "PASS" and got[("req_ok", 2)].status == "PASS"
    # req_tight fails wherever accuracy < 0.999; its margins are negative there
    for x in range(3):
        p, v = plain[("req_tight", x)], got[("req_tight", x)]
        if p.status == "FAIL":
            inside = abs(p.margin) <= errors[x]
            assert v.status == ("INCONCLUSIVE" if inside else "FAIL"), (x, p.margin, errors[x])
    assert any(got[("req_tight", x)].status == "INCONCLUSIVE" for x in range(3))
    assert all(v.fails_gate for v in got.values() if v.status == "INCONCLUSIVE")


def test_inconclusive_is_accepted_only_explicitly(broken, tmp_path):
    res, req, _ = broken
    errors = {x: 10.0 for x in range(3)}  # every margin inside
    records = _plain(res.records)
    approx = approximation_from(_rows(records, errors))
    flag = evaluate(_ok_requirements(req), records, approx, accept_all=True)
    assert {v.status for v in flag} == {"INCONCLUSIVE"}
    assert all(v.is_accepted and not v.fails_gate for v in flag)
    assert flag[0].acceptance() == f"accepted by {ACCEPT_FLAG}"
    lined = tmp_path / "req.props"
    lined.write_text(
        '// ACCEPT_INCONCLUSIVE (x=0): waiting for the game verdict\n"req_ok": R{"c_rate"}>=0.9 [ F "end" ];\n'
    )
    got = {v.point.x: v for v in evaluate(_ok_requirements(lined), records, approx)}
    assert got[0].is_accepted and not got[0].fails_gate
    assert got[0].acceptance() == f"accepted by {lined}:1 (waiting for the game verdict)"
    assert got[1].status == "INCONCLUSIVE" and got[1].fails_gate


def test_a_result_out_of_its_time_budget_is_inconclusive(broken):
    res, req, _ = broken
    rec = res.records[0]
    run = rec.run
    (prop,) = [p for p in read_properties(path=req) if p.name == "req_ok"]
    timed = dataclasses.replace(
        run,
        results=tuple(
            timed_out_result(prop, 60, "storm on the compact model") if r.name == "req_ok" else r for r in run.results
        ),
    )
    rec2 = dataclasses.replace(rec, runs=(timed,) + rec.runs[1:])
    (v,) = [v for v in evaluate(_ok_requirements(req), [rec2]) if v.requirement.name == "req_ok"]
    assert v.status == "INCONCLUSIVE" and "time budget" in v.reason and v.fails_gate


def _game(status: str) -> GameEvidence:
    return GameEvidence(status, 1000, 0.5, 0.45, 0.55, 0.99, "Clopper-Pearson", "")


def test_an_inconclusive_finite_verdict_is_decided_by_the_game_or_accepted(broken, tmp_path):
    """The finite layer's INCONCLUSIVE goes through issue 26's rule (pipeline/gate.py): a
    deciding game decides it; an undecided game leaves it INCONCLUSIVE, which fails the gate
    unless an ACCEPT_INCONCLUSIVE line covers the point."""
    res, _, _ = broken
    records = _plain(res.records)
    lined = tmp_path / "req.props"
    lined.write_text('// ACCEPT_INCONCLUSIVE (x=0): waiting for more paths\n"req_ok": R{"c_rate"}>=0.9 [ F "end" ];\n')
    approx = approximation_from(_rows(records, {x: 10.0 for x in range(3)}))  # all inside
    finite = evaluate(_ok_requirements(lined), records, approx)
    assert {v.status for v in finite} == {"INCONCLUSIVE"}
    by_x = {v.point.x: v for v in finite}
    game = {0: _game("UNDECIDED"), 1: _game("UNDECIDED"), 2: _game("PASS")}
    gated = {v.point.x: GatedVerdict(v, game[v.point.x]) for v in by_x.values()}
    assert gated[2].status == "PASS" and not gated[2].fails_gate
    assert gated[1].status == "INCONCLUSIVE" and gated[1].fails_gate
    assert gated[0].status == "INCONCLUSIVE" and gated[0].is_accepted and not gated[0].fails_gate
    assert gated[0].message().endswith(f"accepted by {lined}:1 (waiting for more paths)")
    assert GatedVerdict(by_x[0], _game("FAIL")).status == "FAIL"
    # a broken requirement stays one ERROR line naming its file:line
    (broken_one,) = [v for v in res.verdicts if v.requirement.name == "req_syntax"]
    assert broken_one.status == "ERROR" and broken_one.fails_gate
    assert broken_one.message().startswith(f"ERROR {broken[1]}:4:")


def test_the_measured_error_includes_the_half_width():
    assert ApproximationError("accuracy", -0.02, 0.005).bound == pytest.approx(0.025)
