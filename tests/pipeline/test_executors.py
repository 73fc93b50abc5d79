"""Executors (issue 9): a Dask LocalCluster gives the local executor's records; a worker
killed mid-sweep loses no finished record (its point is retried, or reported missing by
label); the one-at-a-time design; the sensitivity tornado on hand-made records."""

from __future__ import annotations

import functools
import hashlib
import json
import math
import os
import sys
from pathlib import Path

import pytest

from generator.errors import SweepError
from generator.cli.common import report_missing
from generator.engines.base import CheckRun, PropertyResult
from generator.pipeline.records import Point, Record
from generator.model.params import DEFAULT_PARAMS
from generator.pipeline.sweep import load_sweep, missing_labels, points, run_point, run_sweep

pytest.importorskip("distributed")

SWEEP = """
[sweep]
name = "t"
engine = "storm"
params = "{params}"
properties = ["accuracy.props", "efficiency.props"]
[grid]
robot = ["high"]
design_mix = [0.5]
x = [0, 1, 2]
p = [0.0, 0.5]
[grid.params]
"game.rounds" = [2]
"""
VOLATILE = {"seconds", "created", "machine", "checksum", "cached"}


@pytest.fixture(scope="module")
def spec(tmp_path_factory):
    f = tmp_path_factory.mktemp("spec") / "t.toml"
    f.write_text(SWEEP.format(params=DEFAULT_PARAMS))
    return load_sweep(f)


@pytest.fixture(scope="module")
def local(spec, tmp_path_factory):
    """The local executor's records (one process): the reference."""
    res = tmp_path_factory.mktemp("local")
    return res, run_sweep(spec, results=res, jobs=1, progress=False)


@pytest.fixture
def by_value():
    """Ship this module's functions to spawned Dask workers by value (they cannot import it)."""
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    yield
    cloudpickle.unregister_pickle_by_value(sys.modules[__name__])


def _stable(rec):
    """A record without its timing/host fields, and without the timings inside its runs."""
    rec = rec if isinstance(rec, dict) else rec.to_json()
    out = {k: v for k, v in rec.items() if k not in VOLATILE}
    out["runs"] = [{k: v for k, v in run.items() if not k.endswith("seconds")} for run in rec.get("runs", [])]
    for run in out["runs"]:
        run["results"] = [{k: v for k, v in r.items() if not k.endswith("seconds")} for r in run["results"]]
    return out


def _values(records):
    return {(r.point.x, r.point.p): {x.name: x.value for x in r.run.results} for r in records if r.ok}


def _files(res: Path) -> set[str]:
    return {f.name for f in (res / "records" / "t").glob("*.json")}


def _killer(spec, point, out_dir, force=False, *, victim, marker_dir, always=False):
    """run_point, except that the worker checking ``victim`` dies (os._exit) -- on its first
    attempt only (a marker file makes it one-shot), or on every attempt (``always``)."""
    if point.label() == victim:
        marker = Path(marker_dir) / ("killed-" + hashlib.sha256(victim.encode()).hexdigest()[:12])
        if always or not marker.exists():
            marker.write_text(f"killed pid {os.getpid()}\n")
            os._exit(3)
    return run_point(spec, point, out_dir, force)


def test_dask_local_cluster_gives_the_local_records(spec, local, tmp_path):
    ref_dir, ref = local
    recs = run_sweep(spec, results=tmp_path, jobs=2, progress=False, executor="dask")
    assert len(recs) == len(points(spec)) == 6
    assert all(r.ok for r in recs)
    assert [r.key for r in recs] == [r.key for r in ref]  # same order, hashes
    assert _values(recs) == _values(ref)
    assert [_stable(r) for r in recs] == [_stable(r) for r in ref]  # same keys and values
    assert [sorted(r.to_json()) for r in recs] == [sorted(r.to_json()) for r in ref]
    assert _files(tmp_path) == _files(ref_dir)  # written by the workers
    for f in (tmp_path / "records" / "t").glob("*.json"):
        assert _stable(json.loads(f.read_text())) == _stable(
            json.loads((ref_dir / "records" / "t" / f.name).read_text())
        )
    # a second run on the cluster reuses every record (the cache works the same there)
    again = run_sweep(spec, results=tmp_path, jobs=2, progress=False, executor="dask")
    assert all(r.cached for r in again)


def test_killed_worker_is_retried_and_nothing_is_lost(spec, local, tmp_path, by_value):
    _, ref = local
    victim = points(spec)[3].label()
    fn = functools.partial(_killer, victim=victim, marker_dir=str(tmp_path))
    recs = run_sweep(spec, results=tmp_path / "res", jobs=2, progress=False, executor="dask", point_fn=fn)
    assert list(tmp_path.glob("killed-*")), "the victim's worker was never killed"
    assert missing_labels(recs) == []
    assert all(r.ok for r in recs)
    assert _values(recs) == _values(ref)
    assert [r.key for r in recs] == [r.key for r in ref]
    assert len(_files(tmp_path / "res")) == 6


def test_a_point_that_keeps_killing_its_worker_is_reported_missing(spec, local, tmp_path, by_value, capsys):
    _, ref = local
    victim = points(spec)[2].label()
    fn = functools.partial(_killer, victim=victim, marker_dir=str(tmp_path), always=True)
    recs = run_sweep(spec, results=tmp_path / "res", jobs=2, progress=False, executor="dask", point_fn=fn, retries=0)
    assert missing_labels(recs) == [victim]  # exactly that point
    miss = next(r for r in recs if r.missing)
    assert not miss.ok and "KilledWorker" in miss.error
    ok = [r for r in recs if r.ok]
    assert len(ok) == 5  # the finished records
    assert _values(ok) == {k: v for k, v in _values(ref).items() if k != (points(spec)[2].x, points(spec)[2].p)}
    assert len(_files(tmp_path / "res")) == 5  # and they are on disk
    report_missing(spec.name, recs, tmp_path / "res" / "records" / spec.name)  # hrc's lines
    err = capsys.readouterr().err
    assert f"MISSING {victim}" in err and "1 of 6 point(s) missing" in err


def test_local_pool_keeps_finished_records_when_a_worker_dies(spec, local, tmp_path):
    # the local executor cannot retry (a dead worker breaks the pool): the finished records
    # are kept and the unfinished points are reported missing, the killed one among them
    _, ref = local
    pts = points(spec)
    victim = pts[-1].label()
    fn = functools.partial(_killer, victim=victim, marker_dir=str(tmp_path), always=True)
    recs = run_sweep(spec, results=tmp_path / "res", jobs=2, progress=False, point_fn=fn)
    missing = missing_labels(recs)
    assert victim in missing
    ok = [r for r in recs if r.ok]
    assert len(ok) + len(missing) == len(pts)
    assert len(_files(tmp_path / "res")) == len(ok)
    assert all(_values(ref)[k] == v for k, v in _values(ok).items())


def _write_then_die(spec, point, out_dir, force=False, *, victim):
    """run_point, and the worker that checked ``victim`` dies after writing its record."""
    rec = run_point(spec, point, out_dir, force)
    if point.label() == victim:
        os._exit(3)
    return rec


def test_a_record_written_before_its_worker_died_is_kept(spec, local, tmp_path):
    """A worker that wrote its point's record and died before returning it breaks the local
    pool: the record on disk (it verifies) is returned as the point's, not reported missing."""
    _, ref = local
    pts = points(spec)
    victim = pts[0].label()
    fn = functools.partial(_write_then_die, victim=victim)
    recs = run_sweep(spec, results=tmp_path / "res", jobs=1, progress=False, point_fn=fn)
    by_label = {r.label: r for r in recs}
    assert by_label[victim].ok and not by_label[victim].missing
    assert _values([by_label[victim]]) == _values([r for r in ref if r.label == victim])
    assert len(_files(tmp_path / "res")) == sum(r.ok for r in recs)


def test_executor_options(spec, tmp_path):
    with pytest.raises(SweepError, match="--scheduler"):
        run_sweep(spec, results=tmp_path, scheduler="tcp://127.0.0.1:1", progress=False)
    with pytest.raises(SweepError, match="cannot reach the Dask scheduler"):
        from generator.pipeline.executors import dask_client

        with dask_client(scheduler="tcp://127.0.0.1:9", timeout=2):
            pass
    from generator.cli.main import build_parser

    a = build_parser().parse_args(["sweep", "--executor", "dask", "--scheduler", "tcp://h:8786"])
    assert (a.executor, a.scheduler) == ("dask", "tcp://h:8786")
    a = build_parser().parse_args(["verify"])
    assert (a.executor, a.scheduler) == ("local", None)


# --------------------------------------------------------------------------- designs

OAT = """
[sweep]
name = "oat"
params = "{params}"
properties = ["efficiency.props"]
[grid]
design = "{design}"
robot = ["high"]
design_mix = [0.5]
x = [1, 2]
[grid.params]
"game.rounds" = [20]
"fatigue.k_work" = [0.1, 0.15, 0.2]
"human.k" = [0.5, 1.3]
"""


def _design(tmp_path, design):
    f = tmp_path / f"{design}.toml"
    f.write_text(OAT.format(params=DEFAULT_PARAMS, design=design))
    return load_sweep(f)


def test_one_at_a_time_design(tmp_path):
    spec = _design(tmp_path, "one-at-a-time")
    sets = {tuple(sorted(pt.overrides)) for pt in points(spec)}
    base = (("game.rounds", 20),)
    # baseline + k_work 0.1, 0.2 (0.15 is paper.toml's value: the baseline) + human.k 0.5, 1.3
    assert sets == {
        base,
        (("fatigue.k_work", 0.1), ("game.rounds", 20)),
        (("fatigue.k_work", 0.2), ("game.rounds", 20)),
        (("game.rounds", 20), ("human.k", 0.5)),
        (("game.rounds", 20), ("human.k", 1.3)),
    }
    assert len(points(spec)) == 5 * 2
    assert points(spec)[0].overrides == base
    # the default stays the full cartesian product
    assert len(points(_design(tmp_path, "cartesian"))) == 3 * 2 * 2
    bad = tmp_path / "bad.toml"
    bad.write_text(OAT.format(params=DEFAULT_PARAMS, design="latin"))
    with pytest.raises(SweepError, match="grid.design"):
        load_sweep(bad)


def test_the_sensitivity_sweep_file():
    from generator.paths import DEFAULT_SWEEP

    spec = load_sweep(DEFAULT_SWEEP.parent / "sweep_sensitivity.toml")
    pts = points(spec)
    assert spec.design == "one-at-a-time" and len(pts) == (1 + 6 * 4) * 2
    assert all(dict(p.overrides)["game.rounds"] == 20 for p in pts)
    assert {p.x for p in pts} == {1, 2} and {p.robot for p in pts} == {"high"}
    assert {k for p in pts for k, _ in p.overrides} == {
        "game.rounds",
        "trust.scenarios.nrm_quit.beta",
        "trust.scenarios.nrm_unchecked.beta",
        "fatigue.k_work",
        "fatigue.k_rest",
        "fatigue.lambda",
        "human.k",
    }


# --------------------------------------------------------------------------- tornado


def _rec(x, overrides, eff, fat):
    def res(name, value):
        return PropertyResult(
            name=name, text="", value=value, exact=None, lower=None, upper=None, kind="numeric", error=None, seconds=0.0
        )

    run = CheckRun(
        engine="storm",
        engine_version="",
        constants={},
        states=None,
        transitions=None,
        choices=None,
        observations=None,
        build_seconds=0.0,
        results=(res("efficiency", eff), res("fatigue_mean", fat)),
    )
    return Record(
        sweep="oat",
        point=Point("high", 0.5, x, 0.5, tuple(sorted(overrides.items()))),
        status="ok",
        toolkit_version="",
        runs=(run,),
    )


def test_tornado_by_hand(tmp_path):
    from generator.studies.sensitivity import swings, tornado

    r = {"game.rounds": 20}
    recs = []
    for x, k in ((1, 1.0), (2, 2.0)):
        recs += [
            _rec(x, r, 100 * k, 2.0),  # baseline
            _rec(x, r | {"a": 0.5}, 90 * k, 2.0),
            _rec(x, r | {"a": 1.5}, 120 * k, 2.0),
            _rec(x, r | {"b": 1}, 101 * k, 1.0),
            _rec(x, r | {"b": 3}, 98 * k, 4.0),
        ]
    recs.append(
        Record(sweep="oat", point=Point("high", 0.5, 1, 0.5), status="error", toolkit_version="", error="failed")
    )  # ignored
    rows = {(s.strategy, s.metric, s.parameter): s for s in swings(recs, defaults={"a": 1.0})}
    a = rows[("single-round", "efficiency", "a")]
    assert (a.min, a.max, a.baseline, a.swing_pct) == (90, 120, 100, pytest.approx(30.0))
    assert (a.low_value, a.high_value, a.at_low, a.at_high, a.n_values) == (0.5, 1.5, 90, 120, 3)
    b = rows[("multi-round", "fatigue_mean", "b")]
    assert (b.min, b.max, b.swing_pct) == (1.0, 4.0, pytest.approx(150.0))
    assert b.default is None and math.isnan(b.at_low) is False  # b's default is unknown
    assert rows[("multi-round", "efficiency", "b")].swing == pytest.approx(6.0)
    assert ("single-round", "efficiency", "game.rounds") not in rows  # fixed, not varied
    paths = tornado(recs, tmp_path / "fig", defaults={"a": 1.0})
    names = {p.name for p in paths}
    assert {
        "sensitivity_tornado.png",
        "sensitivity_tornado.svg",
        "sensitivity_heatmap.png",
        "sensitivity_heatmap.svg",
        "sensitivity.csv",
    } <= names
    assert all(p.stat().st_size > 0 for p in paths)
    # a full cartesian grid: the baseline is the middle value of each key
    grid = [_rec(1, {"a": av, "b": bv}, 10 * av + bv, 1.0) for av in (0.5, 1.0, 1.5) for bv in (1, 2, 3)]
    g = {(s.metric, s.parameter): s for s in swings(grid)}
    assert g[("efficiency", "a")].baseline == 12.0
    assert (g[("efficiency", "a")].min, g[("efficiency", "a")].max) == (7.0, 17.0)
    assert (g[("efficiency", "b")].min, g[("efficiency", "b")].max) == (11.0, 13.0)
