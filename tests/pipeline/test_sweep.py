"""The sweep runner: new property files need no code change, failing points do not lose
finished ones, the content-hash cache reuses unchanged points and recomputes corrupted
ones, parallel workers give the same records, collation and the paper tables."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from generator.pipeline.collate import paper_comparison, sign_agreement
from generator.errors import SweepError
from generator.model.params import DEFAULT_PARAMS
from generator.pipeline.sweep import bound_of, load_sweep, points, run_sweep

SWEEP = """
[sweep]
name = "{name}"
engine = "storm"
params = "{params}"
properties = {props}
[grid]
robot = {robots}
design_mix = [0.5]
x = {xs}
p = {p}
[grid.params]
"game.rounds" = [2]
"""


def _spec(tmp: Path, *, name="t", props=None, robots='["high"]', xs="[0, 1]", p="[0.0, 0.5]"):
    props = props or ["accuracy.props"]
    f = tmp / f"{name}.toml"
    f.write_text(SWEEP.format(name=name, params=DEFAULT_PARAMS, props=json.dumps(props), robots=robots, xs=xs, p=p))
    return load_sweep(f)


def _values(records):
    return {(r.point.x, r.point.p): {x.name: x.value for x in r.run.results} for r in records if r.ok}


def test_a_new_property_file_is_checked_without_code_change(tmp_path):
    extra = tmp_path / "mine.props"
    # no-trust at p=0 quits every round: 2 re-executions in 2 rounds, no check (by hand)
    extra.write_text('// my question\n"my_rexec": R{"rexec"}=? [ F "end" ];\n"my_checks": R{"checks"}=? [ F "end" ];\n')
    spec = _spec(tmp_path, props=[str(extra)], xs="[0]", p="[0.0]")
    recs = run_sweep(spec, results=tmp_path / "res", jobs=1, progress=False)
    vals = _values(recs)[(0, 0.0)]
    assert vals["my_rexec"] == pytest.approx(2.0, abs=1e-9)
    assert vals["my_checks"] == pytest.approx(0.0, abs=1e-9)


def test_failing_point_is_recorded_and_the_others_finish(tmp_path):
    spec = _spec(tmp_path, robots='["high", "nosuchrobot"]', xs="[0]", p="[0.5]")
    recs = run_sweep(spec, results=tmp_path / "res", jobs=1, progress=False)
    status = {r.point.robot: r.status for r in recs}
    assert status == {"high": "ok", "nosuchrobot": "error"}
    err = next(r for r in recs if not r.ok)
    assert "nosuchrobot" in err.error
    # the error record names its parameter file like the others, so a `params=` SCOPE or
    # XFAIL line still sees it (an ERROR verdict, not a gap in coverage)
    assert err.params_file == spec.params_file.name == next(r for r in recs if r.ok).params_file
    files = list((tmp_path / "res" / "records" / "t").glob("*.json"))
    assert len(files) == 2  # the finished point's record and the error record


def test_cache_reuses_and_detects_corruption(tmp_path):
    spec = _spec(tmp_path)
    res = tmp_path / "res"
    first = run_sweep(spec, results=res, jobs=1, progress=False)
    assert not any(r.cached for r in first)
    second = run_sweep(spec, results=res, jobs=1, progress=False)
    assert all(r.cached for r in second)
    assert _values(first) == _values(second)
    # corrupt one record: change a value without fixing its checksum
    victim = sorted((res / "records" / "t").glob("*.json"))[0]
    data = json.loads(victim.read_text())
    data["runs"][0]["results"][0]["value"] = 12345.0
    victim.write_text(json.dumps(data))
    third = run_sweep(spec, results=res, jobs=1, progress=False)
    assert sum(1 for r in third if not r.cached) == 1
    assert _values(third) == _values(first)
    # a truncated file is recomputed too
    victim.write_text(victim.read_text()[:50])
    fourth = run_sweep(spec, results=res, jobs=1, progress=False)
    assert sum(1 for r in fourth if not r.cached) == 1
    assert _values(fourth) == _values(first)


def test_parallel_workers_give_identical_records(tmp_path):
    spec = _spec(tmp_path)
    a = run_sweep(spec, results=tmp_path / "a", jobs=1, progress=False)
    b = run_sweep(spec, results=tmp_path / "b", jobs=2, progress=False)
    assert _values(a) == _values(b)
    assert [r.key for r in a] == [r.key for r in b]


def test_records_are_self_describing(tmp_path):
    spec = _spec(tmp_path, xs="[2]", p="[0.5]")
    typed = run_sweep(spec, results=tmp_path / "res", jobs=1, progress=False)[0]
    # the file on disk is the record's JSON
    (path,) = (tmp_path / "res" / "records" / "t").glob("*.json")
    rec = json.loads(path.read_text())
    assert rec == {**typed.to_json(), "checksum": typed.checksum}
    assert rec["status"] == "ok"
    assert rec["point"] == {
        "robot": "high",
        "design_mix": 0.5,
        "x": 2,
        "strategy": "multi-round",
        "p": 0.5,
        "overrides": {"game.rounds": 2},
    }
    run = rec["runs"][0]
    assert run["engine"] == "storm" and run["engine_version"].startswith("stormpy 2.0.0")
    assert run["states"] > 0 and run["transitions"] > run["states"]
    assert len(rec["model"]["sha256"]) == 64 and len(rec["params_digest"]) == 64
    assert rec["properties"]["accuracy"] == 'R{"c_rate"}=? [ F "end" ]'


def test_bad_sweep_files_fail_with_one_line(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text('[sweep]\nname="b"\nproperties=["accuracy.props"]\n[grid]\nrobot=["high"]\ndesign_mix=[0.5]\nx=[7]\n')
    with pytest.raises(SweepError, match=r"grid\.x"):
        load_sweep(f)
    f.write_text('[sweep]\nname="b"\nproperties=["nope.props"]\n[grid]\nrobot=["high"]\ndesign_mix=[0.5]\nx=[0]\n')
    with pytest.raises(SweepError, match="nope.props"):
        load_sweep(f)
    f.write_text(
        '[sweep]\nname="b"\nproperties=["accuracy.props"]\nengin="storm"\n[grid]\n'
        'robot=["high"]\ndesign_mix=[0.5]\nx=[0]\n'
    )
    with pytest.raises(SweepError, match="sweep.engin"):
        load_sweep(f)


def test_default_sweep_is_the_papers():
    spec = load_sweep(None)
    pts = points(spec)
    assert len(pts) == 30  # 5 task mixes x 3 strategies x 2 robots
    assert {(p.robot, p.x, p.p) for p in pts} == {
        (r, x, m) for r in ("high", "low") for x in (0, 1, 2) for m in (0.9, 0.7, 0.5, 0.3, 0.1)
    }


def test_the_spells_sweep_is_the_papers_on_the_spell_chain():
    """sweep_spells.toml: the paper sweep's points and property files, fatigue.model spells."""
    paper = load_sweep(None)
    spells = load_sweep(Path(DEFAULT_PARAMS).parent / "sweep_spells.toml")
    assert spells.name == "spells" and spells.engine == "storm"
    assert spells.property_files == paper.property_files
    assert [(p.robot, p.design_mix, p.x, p.p) for p in points(spells)] == [
        (p.robot, p.design_mix, p.x, p.p) for p in points(paper)
    ]
    assert {p.overrides for p in points(spells)} == {(("fatigue.model", "spells"),)}


def test_bound_of():
    assert bound_of('R{"c_rate"}>=0.9 [ F "end" ]') == (">=", 0.9, 'R{"c_rate"}=? [ F "end" ]')
    assert bound_of('P<0.25 [ F "end" & trust=1 ]') == ("<", 0.25, 'P=? [ F "end" & trust=1 ]')
    assert bound_of('R{"time"}=? [ F "end" ]') is None


def test_paper_comparison_by_hand():
    # synthetic frame: efficiency 100 (no-trust), 110 (single), 121 (multi) at every mix
    rows = []
    for p in (0.9, 0.7, 0.5, 0.3, 0.1):
        for s, e in (("no-trust", 100.0), ("single-round", 110.0), ("multi-round", 121.0)):
            rows.append({"robot": "high", "strategy": s, "p": p, "efficiency": e, "fatigue_end": 2.0, "accuracy": 0.95})
    cmp = paper_comparison(pd.DataFrame(rows))
    eff = cmp[(cmp["metric"] == "efficiency") & (cmp["vs"] == "no-trust")]
    assert eff["ours_%"].iloc[0] == pytest.approx(21.0)  # (121-100)/100
    eff_s = cmp[(cmp["metric"] == "efficiency") & (cmp["vs"] == "single-round")]
    assert eff_s["ours_%"].iloc[0] == pytest.approx(10.0)  # (121-110)/110
    agree, total = sign_agreement(cmp)
    # efficiency: ours > 0 everywhere, the paper is negative only at 0.9/0.1 vs no-trust
    # -> 9 of 10 agree; fatigue and accuracy differences are 0 here ("not positive"), so
    # they agree exactly where the paper is negative: 9 fatigue cells, 8 accuracy cells
    assert total == 30
    assert agree == 9 + 9 + 8


def test_exact_sweep_gives_fractions_equal_to_the_float_values(tmp_path):
    f = tmp_path / "ex.toml"
    f.write_text(
        SWEEP.format(
            name="ex", params=DEFAULT_PARAMS, props='["accuracy.props"]', robots='["high"]', xs="[0]", p="[0.0]"
        ).replace('engine = "storm"', 'engine = "storm"\nexact = true')
    )
    rec = run_sweep(load_sweep(f), results=tmp_path / "r", jobs=1, progress=False)[0]
    # no-trust at p=0 quits every round: accuracy exactly 1 and no unchecked error (by hand)
    assert rec.result("accuracy").kind == "exact" and rec.result("accuracy").exact == "1"
    assert rec.result("errors").exact == "0"


def test_records_of_other_code_are_recomputed(tmp_path, monkeypatch):
    # the code digest is part of the key: a record written by another version of the
    # package (a checkout before a bug fix) is never reused
    import generator.pipeline.point_key as key_module  # the module whose key is patched

    spec = _spec(tmp_path)
    res = tmp_path / "res"
    first = run_sweep(spec, results=res, jobs=1, progress=False)
    assert all(r.cached for r in run_sweep(spec, results=res, jobs=1, progress=False))
    monkeypatch.setattr(key_module, "code_digest", lambda: "0123456789abcdef")
    other = run_sweep(spec, results=res, jobs=1, progress=False)
    assert not any(r.cached for r in other)
    assert _values(other) == _values(first)


def test_sweep_reference_key(tmp_path):
    """[sweep] reference: none, sample or all; unset, sample for engine both and none
    otherwise; anything else is an error naming the key."""
    from generator.errors import SweepError
    from generator.pipeline.sweep import load_sweep, reference_mode, with_engine

    def spec(extra: str):
        f = tmp_path / "s.toml"
        f.write_text(
            f'[sweep]\nname = "s"\nproperties = ["trust.props"]\n{extra}\n[grid]\nrobot = ["high"]\ndesign_mix = [0.5]\nx = [0]\n'
        )
        return load_sweep(f)

    assert reference_mode(spec("")) == "none"
    assert reference_mode(with_engine(spec(""), "both")) == "sample"
    assert reference_mode(with_engine(spec('reference = "all"'), "both")) == "all"
    assert reference_mode(spec('reference = "none"')) == "none"
    with pytest.raises(
        SweepError, match=r"s\.toml: key 'sweep\.reference': expected one of 'none', 'sample', 'all', got 'some'"
    ):
        spec('reference = "some"')
