"""Typed sweep records: the JSON on disk round-trips through Record, a tampered file is
refused, "newest" means the latest `created` (not the file's mtime), and with two engines
both runs and their cross-check reach the record and the tables."""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path

import pytest

from generator.engines.prism import PrismEngine
from generator.errors import RecordError
from generator.model.params import DEFAULT_PARAMS
from generator.pipeline.collate import records_frame
from generator.pipeline.records import Point, Record, load_records, newest, read_record, write_record
from generator.pipeline.sweep import load_sweep, run_sweep

SWEEP = f"""
[sweep]
name = "{{name}}"
engine = "{{engine}}"
params = "{DEFAULT_PARAMS}"
properties = ["efficiency.props", "accuracy.props"]
[grid]
robot = ["high"]
design_mix = [0.5]
x = [2]
p = "design_mix"
[grid.params]
"game.rounds" = [2]
"""


def _sweep(tmp: Path, engine: str = "storm") -> list[Record]:
    f = tmp / f"{engine}.toml"
    f.write_text(SWEEP.format(name=engine, engine=engine))
    return run_sweep(load_sweep(f), results=tmp / "res", jobs=1, progress=False)


def test_record_json_round_trip(tmp_path):
    (rec,) = _sweep(tmp_path)
    (path,) = (tmp_path / "res" / "records" / "storm").glob("*.json")
    stored = json.loads(path.read_text())
    again = read_record(path)
    assert again.to_json() == {k: v for k, v in stored.items() if k != "checksum"}
    assert again == dataclasses.replace(rec, checksum=stored["checksum"])
    assert again.point == Point("high", 0.5, 2, 0.5, (("game.rounds", 2),))
    assert again.point.strategy == "multi-round" and again.engines == ("storm",)
    assert again.values()["efficiency"] == rec.run.result("efficiency").value


def test_a_tampered_record_is_refused(tmp_path):
    _sweep(tmp_path)
    (path,) = (tmp_path / "res" / "records" / "storm").glob("*.json")
    data = json.loads(path.read_text())
    data["runs"][0]["results"][0]["value"] = 12345.0
    path.write_text(json.dumps(data))
    with pytest.raises(RecordError, match="checksum"):
        read_record(path)
    assert load_records(path.parent) == []  # and it is not collated


def test_newest_is_by_created_not_mtime(tmp_path):
    (rec,) = _sweep(tmp_path)
    old = dataclasses.replace(rec, created="2020-01-01T00:00:00+00:00", key="old")
    new = dataclasses.replace(rec, created="2030-01-01T00:00:00+00:00", key="new")
    d = tmp_path / "two"
    write_record(d / "b.json", new)
    write_record(d / "a.json", old)
    os.utime(d / "b.json", (0, 0))  # the newer record has the older file
    assert [r.key for r in load_records(d)] == ["new"]
    assert newest([new, old])[rec.label].key == "new"


@pytest.mark.skipif(not PrismEngine().available(), reason="PRISM not installed (set PRISM=)")
def test_both_engines_reach_the_record_and_the_tables(tmp_path):
    (rec,) = _sweep(tmp_path, "both")
    assert rec.ok, rec.error
    assert rec.engines == ("storm", "prism")
    assert rec.cross_check and {c.status for c in rec.cross_check} == {"agree"}
    again = read_record(next((tmp_path / "res" / "records" / "both").glob("*.json")))
    assert again.engines == ("storm", "prism") and again.cross_check == rec.cross_check
    df = records_frame([again])
    # PRISM's value within the cross-check tolerance of Storm's (both engines, independently)
    assert df["prism:efficiency"].iloc[0] == pytest.approx(df["efficiency"].iloc[0], rel=1e-6)
    assert df["check:efficiency"].iloc[0] == "agree"
