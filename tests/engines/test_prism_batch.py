"""PRISM's runs computed ahead (engines/prism/batch.py, verify's cross-check step): one PRISM
call for all bindings of a model file, and a point answered from it only when model text,
properties, constants and engine settings are those of the call; anything else runs PRISM."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import ClassVar

import pytest

from generator.engines.base import CheckRun, PropertyResult
from generator.engines.prism import PrismEngine
from generator.engines.prism.batch import BATCH_ENV, PrefetchedPrismEngine, prefetch
from generator.engines.prism.server import SERVER_ENV
from generator.props.files import NamedProperty

PROPS = (NamedProperty(name="reach", text='P=? [ F "goal" ]', line=1),)


def _run(constants, value, timed_out=False):
    r = PropertyResult(
        name="reach",
        text=PROPS[0].text,
        value=value,
        exact=None,
        lower=None,
        upper=None,
        kind="numeric",
        error="timed out" if timed_out else None,
        seconds=0.0,
        timed_out=timed_out,
    )
    return CheckRun(
        engine="prism",
        engine_version="PRISM 4.10.2-dev (fake)",
        constants=dict(constants),
        states=3,
        transitions=5,
        choices=None,
        observations=None,
        build_seconds=0.0,
        results=(r,),
    )


@dataclasses.dataclass(frozen=True)
class CountingPrism(PrismEngine):
    """check_sweep answers reach = x / 10 and notes its calls (no JVM); its settings are
    PrismEngine's, so the sweep's PRISM finds what it stored."""

    calls: ClassVar[list] = []

    def check_sweep(self, *, model, properties, bindings, exact=False):
        self.calls.append(list(bindings))
        return [_run(b, b["x"] / 10, timed_out=b["x"] == 9) for b in reversed(bindings)]


@pytest.fixture
def model(tmp_path, fake_prism):
    fake_prism({"*": "0.5"})  # PrismEngine().version() asks the stand-in
    m = tmp_path / "m.pm"
    m.write_text("dtmc\nconst int x;\nmodule m s:[0..1] init 0; [] s=0 -> (s'=1); endmodule\n")
    return m


def test_one_call_for_all_bindings_then_answers_from_the_store(tmp_path, model, monkeypatch):
    folder = tmp_path / "ahead"
    folder.mkdir()
    counting = CountingPrism()
    counting.calls.clear()
    bindings = [{"x": 0}, {"x": 1}, {"x": 2}, {"x": 9}]
    # runs come back in another order: each is stored under its own constants; the timed-out
    # one is not stored (a batch may take longer than one point may)
    assert prefetch(folder, model, PROPS, bindings, engine=counting) == 3
    assert counting.calls == [bindings]
    assert prefetch(folder, model, PROPS, bindings, engine=counting) == 0  # nothing left to run
    assert len(counting.calls) == 2 and counting.calls[1] == [{"x": 9}]

    asked = []
    monkeypatch.setattr(
        PrismEngine, "check_sweep", lambda self, **kw: asked.append(kw["bindings"]) or [_run(kw["bindings"][0], -1.0)]
    )
    monkeypatch.setenv(BATCH_ENV, str(folder))
    sweep_prism = PrefetchedPrismEngine()
    assert sweep_prism.check(model=model, properties=PROPS, constants={"x": 1}).results[0].value == 0.1
    assert asked == []
    # not in the store: PRISM runs as before
    for kw in (
        {"constants": {"x": 3}},
        {"constants": {"x": 1}, "properties": (dataclasses.replace(PROPS[0], text="P=? [ F s=1 ]"),)},
        {"constants": {"x": 9}},
    ):
        got = sweep_prism.check(model=model, properties=kw.get("properties", PROPS), constants=kw["constants"])
        assert got.results[0].value == -1.0
    other = dataclasses.replace(sweep_prism, epsilon=1e-6)  # other settings: other runs
    assert other.check(model=model, properties=PROPS, constants={"x": 1}).results[0].value == -1.0
    model.write_text(model.read_text() + "\n")  # another model text
    assert sweep_prism.check(model=model, properties=PROPS, constants={"x": 1}).results[0].value == -1.0
    assert len(asked) == 5
    monkeypatch.delenv(BATCH_ENV)  # outside verify: PRISM
    assert sweep_prism.check(model=model, properties=PROPS, constants={"x": 2}).results[0].value == -1.0


def test_verify_asks_prism_once_per_model_file(tmp_path, monkeypatch):
    """The real PRISM behind a wrapper that logs its calls: verify's cross-check of a 2-point
    sweep (one model file, x = 0 and 2) makes one model-checking call, and the records hold
    what PRISM says of each point on its own."""
    import sys

    from generator.pipeline.sweep import load_sweep, run_sweep

    real = PrismEngine()
    if not real.available():
        pytest.skip(real.unavailable_reason())
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "pipeline"))
    import test_verify_prism as vp  # its 2-point sweep, properties and requirement

    log = tmp_path / "calls.txt"
    wrapper = tmp_path / "prism"
    wrapper.write_text(f'#!/bin/sh\necho "$@" >> {log}\nexec {real._resolve()} "$@"\n')
    wrapper.chmod(0o755)
    monkeypatch.setenv("PRISM", str(wrapper))
    monkeypatch.setenv(SERVER_ENV, "0")  # a JVM per call, so that the wrapper sees each call
    res = vp._verify(tmp_path / "v", prism_cross_check=True)
    line = "PRISM ahead of the sweep: 1 calls for 2 points (2 runs stored, each its own JVM)"
    assert res.exit_code == 0 and line in res.notes
    calls = [line for line in log.read_text().splitlines() if line != "-version"]
    assert len(calls) == 1 and "-const x=0:2:2,p=0.5" in calls[0], calls
    spec = load_sweep(tmp_path / "v" / "xcheck.toml")
    spec = dataclasses.replace(
        spec, engine="prism", property_files=spec.property_files + (tmp_path / "v" / "req.props",)
    )
    alone = run_sweep(spec, results=tmp_path / "alone", jobs=1, progress=False, force=True)
    for rec, one in zip(res.records, alone):
        got = {r.name: r.value for r in rec.runs[1].results}
        assert got == {r.name: r.value for r in one.runs[0].results} and len(got) == 4
