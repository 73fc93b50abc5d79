"""`hrc verify` cross-checks a float storm sweep against PRISM when PRISM is installed and
fails on any mismatch; the summary line counts points, properties, the largest relative
difference and the mismatches. PRISM is the stand-in of tests/conftest.py (its answers
chosen here) or, in the last test, the real one (skipped without it)."""

from __future__ import annotations

from pathlib import Path

import pytest

from generator.engines.prism import PrismEngine
from generator.model.params import DEFAULT_PARAMS
from generator.pipeline.verify import verify

SWEEP = f"""
[sweep]
name = "xcheck"
engine = "storm"
params = "{DEFAULT_PARAMS}"
properties = ["{{props}}"]
[grid]
robot = ["high"]
design_mix = [0.5]
x = [0, 2]
p = "design_mix"
[grid.params]
"game.rounds" = [2]
"""
# on the 2-round game every path reaches "end"; "F end & false" is impossible (hand-derived)
PROPS = '"terminates": P=? [ F "end" ];\n"never": P=? [ F "end" & false ];\n'
REQ = '// RATIONALE: test\n// SCOPE: x=0,2 robot=high\n"req_end": P>=0.99 [ F "end" ];\n'


def _verify(tmp: Path, **kw):
    tmp.mkdir(parents=True, exist_ok=True)
    props = tmp / "two.props"
    props.write_text(PROPS)
    sweep = tmp / "xcheck.toml"
    sweep.write_text(SWEEP.format(props=props))
    req = tmp / "req.props"
    req.write_text(REQ)
    return verify(
        results=tmp / "results",
        jobs=1,
        sweep_file=sweep,
        requirements_file=req,
        goldens=False,
        belief=False,
        progress=False,
        figures=False,
        pdf=False,
        **kw,
    )


def test_verify_fails_on_a_prism_mismatch_and_counts_it(tmp_path, fake_prism):
    fake_prism({"terminates": "1.0", "never": "0.25", "req_end": "true", "req_end__value": "1.0"})
    res = _verify(tmp_path, prism_cross_check=True)
    assert res.engine == "both" and res.exit_code == 1
    assert all("engines disagree on never" in r.error for r in res.sweep_errors) and len(res.sweep_errors) == 2
    s = res.cross_check
    assert (s.points, s.mismatches, s.unsupported) == (2, 2, 0)
    assert s.line().startswith("cross-check: 2 points, 4 properties, max rel. diff ")
    assert ", 2 mismatches" in s.line()


def test_verify_passes_when_prism_agrees_and_not_without_the_option(tmp_path, fake_prism):
    fake_prism({"terminates": "1.0", "never": "0.0", "req_end": "true", "req_end__value": "1.0"})
    res = _verify(tmp_path, prism_cross_check=True)
    assert res.exit_code == 0 and res.cross_check.mismatches == 0 and res.cross_check.points == 2
    assert all(r.engines == ("storm", "prism") for r in res.records)
    alone = _verify(tmp_path / "alone", prism_cross_check=False)
    assert alone.engine == "storm" and alone.cross_check.line().startswith("cross-check: not run")


def test_verify_against_the_real_prism(tmp_path):
    if not PrismEngine().available():
        pytest.skip(f"prism unavailable: {PrismEngine().unavailable_reason()}")
    res = _verify(tmp_path, prism_cross_check=True)
    assert res.exit_code == 0, [r.error for r in res.sweep_errors]
    assert res.cross_check.points == 2 and res.cross_check.mismatches == 0
    assert res.cross_check.max_rel_diff <= 1e-9
