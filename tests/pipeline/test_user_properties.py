"""A user's own property file never breaks the suite or `make verify`: the repo's
properties/ is copied into a temporary folder with an extra user file (the five questions
of issue 15 and a golden), HRC_PROPERTIES points the toolkit at it, and the tests that read
the property library, and `hrc verify` with the user file added to the paper sweep, pass."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from generator.paths import DEFAULT_PARAMS, DEFAULT_SWEEP, ROOT

pytest.importorskip("stormpy")

USER_FILE = """// A new user's questions (issue 15), unnamed on purpose
P=? [ F (r<10 & ah=2 & out=2) ]
P=? [ G !(ah=3) ]
P=? [ F fa>=8 ]
R{"checks"}=? [ C<=80 ]
R{"trust_end"}=? [ F "end" ]
// no-trust at p=0 quits every (complex) task: no wrong pick can slip through unchecked
// RESULT (x=0,p=0): 0
"user_errors": R{"errors"}=? [ C<=80 ];
"""
# outside the compact fragment: checked on the full model (in the suite test only; in the
# verify test it would build the 700k-state model at each of the 30 points)
LTL = '"user_ltl": P=? [ F (trust>=6 & F trust<3) ];\n'


# the tests that read the property library
RELEVANT = ["tests/engines/test_compact.py", "tests/pipeline/test_check.py",
            "tests/pipeline/test_sweep.py", "tests/props"]


@pytest.fixture
def user_library(tmp_path):
    lib = tmp_path / "properties"
    shutil.copytree(ROOT / "properties", lib)
    (lib / "newuser.props").write_text(USER_FILE)
    return lib


def _with_ltl(lib: Path) -> None:
    (lib / "newuser.props").write_text(USER_FILE + LTL)


@pytest.mark.slow
def test_the_suite_passes_with_a_user_property_file(user_library):
    _with_ltl(user_library)
    env = {**os.environ, "HRC_PROPERTIES": str(user_library)}
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           "-m", "not slow", *RELEVANT], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=1800)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
    # the golden in the user's file was collected and checked
    assert "newuser.props" in subprocess.run(
        [sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider",
         "tests/pipeline/test_check.py"], cwd=ROOT, env=env, capture_output=True,
        text=True).stdout


@pytest.mark.slow
def test_verify_passes_with_the_user_file_in_the_paper_sweep(user_library, tmp_path):
    sweep = tmp_path / "sweep_paper.toml"
    text = DEFAULT_SWEEP.read_text().replace('params = "paper.toml"',
                                             f'params = "{DEFAULT_PARAMS}"')
    sweep.write_text(text.replace('"questions.props"]', '"questions.props", "newuser.props"]'))
    assert "newuser.props" in sweep.read_text()
    env = {**os.environ, "HRC_PROPERTIES": str(user_library)}
    hrc = Path(sys.executable).parent / "hrc"
    proc = subprocess.run([str(hrc), "verify", str(sweep), "--results", str(tmp_path / "res"),
                           "--jobs", "2"], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=3600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
    recs = [json.loads(f.read_text()) for f in (tmp_path / "res" / "records").glob("*/*.json")]
    assert len(recs) == 30 and all(r["status"] == "ok" for r in recs)
    for r in recs:                            # the user's questions were answered
        got = {res["name"]: res for res in r["runs"][0]["results"]}
        assert got["user_errors"]["error"] is None
        assert 'P=? [ F (r<10 & ah=2 & out=2) ]' in r["properties"].values()
