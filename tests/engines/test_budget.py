"""The per-property time budget: PRISM is killed at it (its JVM and temporary folder gone),
stormpy is checked between properties; either way the result says ``timed_out``."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import pytest

from generator.engines import activity
from generator.engines.prism import PrismEngine
from generator.engines.storm import StormEngine
from generator.pipeline.progress import activity_folder, current_line, reporting
from generator.props.files import read_properties

psutil = pytest.importorskip("psutil")

MODEL = """dtmc

module m
  s : [0..2] init 0;
  [] s=0 -> 0.5:(s'=1) + 0.5:(s'=2);
  [] s>0 -> (s'=s);
endmodule

label "one" = s=1;
"""
PROPS = 'P=? [ F "one" ];\nP=? [ F s=2 ];\nP>=0.5 [ F s>0 ];\n'


def _files(tmp_path: Path) -> tuple[Path, list]:
    model = tmp_path / "m.pm"
    model.write_text(MODEL)
    props = tmp_path / "m.props"
    props.write_text(PROPS)
    return model, read_properties(path=props)


def test_storm_after_a_property_over_budget_the_rest_time_out(tmp_path):
    model, props = _files(tmp_path)
    full = StormEngine().check(model=model, properties=props, constants={})
    assert [r.value for r in full.results] == [pytest.approx(0.5), pytest.approx(0.5), True]
    assert not any(r.timed_out for r in full.results)
    # every property takes longer than 1 ns: the first is answered, the others not started
    run = StormEngine(budget=1e-9).check(model=model, properties=props, constants={})
    assert run.results[0].value == pytest.approx(0.5) and not run.results[0].timed_out
    assert [r.timed_out for r in run.results[1:]] == [True, True]
    assert all(r.value is None and r.error.startswith("timed out: ") for r in run.results[1:])


@pytest.mark.skipif(not PrismEngine().available(), reason="PRISM not installed (set PRISM=)")
def test_prism_is_killed_at_its_budget_and_leaves_nothing(tmp_path, monkeypatch):
    model, props = _files(tmp_path)
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setenv("TMPDIR", str(tmp))
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", None)  # re-read TMPDIR
    me = psutil.Process()
    # children of this process from earlier tests (one xdist worker runs many) are not the call's
    before = {p.pid for p in me.children(recursive=True)}
    # a JVM does not even start in 0.05 s per property: the call is killed
    run = PrismEngine(budget=0.05).check(model=model, properties=props, constants={})
    assert [r.timed_out for r in run.results] == [True, True, True]
    assert "PRISM was stopped after" in run.results[0].error
    assert list(tmp.iterdir()) == []  # its folder is removed
    time.sleep(0.2)
    assert [
        p
        for p in me.children(recursive=True)
        if p.pid not in before and p.is_running() and p.status() != psutil.STATUS_ZOMBIE
    ] == []
    left = [p for p in psutil.process_iter(["cmdline"]) if any(str(tmp) in a for a in (p.info["cmdline"] or []))]
    assert left == []  # no JVM of that call anywhere
    # with the default budget the same call answers
    ok = PrismEngine().check(model=model, properties=props, constants={})
    assert [r.value for r in ok.results] == [pytest.approx(0.5), pytest.approx(0.5), True]


def test_progress_line_names_point_engine_size_and_elapsed(tmp_path):
    out_dir = tmp_path / "records" / "s"
    with reporting(out_dir, "high x=1 p=0.5"):  # no progress line watches: nothing written
        with activity.doing("prism", "hrc_high.pm", "PRISM -exact req_trust", states=611_024):
            assert not activity_folder(out_dir).exists()
    activity_folder(out_dir).mkdir(parents=True)  # what watching() makes
    with reporting(out_dir, "high x=1 p=0.5"):
        with activity.doing("prism", "hrc_high.pm", "PRISM -exact req_trust", states=611_024):
            f = activity_folder(out_dir) / f"{os.getpid()}.json"
            d = json.loads(f.read_text())
            assert d["phase"] == "PRISM -exact req_trust" and d["states"] == 611_024
            # shown only once it has run for QUIET_SECONDS
            assert current_line(activity_folder(out_dir), now=d["started"] + 1) == ""
            line = current_line(activity_folder(out_dir), now=d["started"] + 42)
    assert line == "high x=1 p=0.5: prism: PRISM -exact req_trust, 611,024 states, hrc_high.pm, 42 s"
    assert not f.exists()  # the step ended: nothing shown
