"""A user's own property file never breaks the toolkit: the repo's properties/ is copied
into a temporary folder with an extra user file (the five questions of issue 15, unnamed,
a golden, and an LTL property outside the compact fragment), and

- HRC_PROPERTIES points the library at the copy;
- every file of the copy reads, the user's files are verify's golden files too, the golden
  passes and none of the properties errors, LTL included (golden_run counts an engine error
  on a property without RESULT line as a failure), on a 2-round model;
- `verify` of a 2-round sweep with the user's file added exits 0 and every record answers
  the user's questions (the paper sweep itself is `make verify`'s, not the suite's)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import generator.pipeline.goldens as goldens_mod
from generator.model.game import build_tables
from generator.paths import DEFAULT_PARAMS, ROOT
from generator.pipeline.goldens import golden_run
from generator.pipeline.verify import verify
from generator.props.files import read_properties
from generator.render.prism import render_model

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
# outside the compact fragment and the sweep's property language (LTL): checked by golden_run
# on the full model, as hrc check checks it; a sweep would reject it before its first point
LTL = '"user_ltl": P=? [ F (trust>=6 & F trust<3) ];\n'

SWEEP = """
[sweep]
name = "user"
engine = "storm"
params = "{params}"
properties = ["efficiency.props", "{user}"]
[grid]
robot = ["high"]
design_mix = [0.5]
x = [0, 1, 2]
p = "design_mix"
[grid.params]
"game.rounds" = [2]
"""
REQ = """// RATIONALE: accuracy requirement of the test
// SCOPE: x=0,1,2 robot=high
"req_acc": R{"c_rate"}>=0.9 [ F "end" ];
"""


@pytest.fixture
def user_library(tmp_path: Path) -> Path:
    lib = tmp_path / "properties"
    shutil.copytree(ROOT / "properties", lib)
    (lib / "newuser.props").write_text(USER_FILE)
    (lib / "newuser_ltl.props").write_text(USER_FILE.replace("user_errors", "user_errors_ltl") + LTL)
    return lib


def test_hrc_properties_points_the_library_at_the_copy(user_library):
    # read when generator.paths is imported: only a fresh interpreter shows it
    out = subprocess.run(
        [sys.executable, "-c", "from generator.paths import PROPERTIES; print(PROPERTIES)"],
        env={"HRC_PROPERTIES": str(user_library), "PATH": "/usr/bin:/bin"},
        capture_output=True,
        text=True,
        cwd=ROOT,
        check=True,
    ).stdout
    assert out.strip() == str(user_library)


def test_the_user_file_is_a_golden_that_passes(user_library, monkeypatch, params, tmp_path):
    for f in sorted(user_library.glob("*.props")):
        assert read_properties(path=f), f
    monkeypatch.setattr(goldens_mod, "PROPERTIES", user_library)
    goldens = [f.name for f in goldens_mod.golden_files()]
    shipped = [f.name for f in sorted((ROOT / "properties").glob("*.props")) if "// RESULT" in f.read_text()]
    assert goldens == sorted(shipped + ["newuser.props", "newuser_ltl.props"])
    model = tmp_path / "hrc_high_p0.5.pm"
    model.write_text(render_model(build_tables(params.replace("game.rounds", 2), "high"), "dtmc", 0.5).text)
    g = golden_run(model, user_library / "newuser_ltl.props")
    assert (g.passed, g.failed) == (1, 0), g.lines


def test_verify_answers_the_users_questions(user_library, tmp_path):
    sweep = tmp_path / "user.toml"
    sweep.write_text(SWEEP.format(params=DEFAULT_PARAMS, user=user_library / "newuser.props"))
    req = tmp_path / "req.props"
    req.write_text(REQ)
    res = verify(
        results=tmp_path / "res",
        jobs=1,
        sweep_file=sweep,
        requirements_file=req,
        goldens=False,
        belief=False,
        progress=False,
        figures=False,
        pdf=False,
    )
    assert res.exit_code == 0, [r.error for r in res.sweep_errors]
    assert len(res.records) == 3 and all(r.status == "ok" for r in res.records)
    for r in res.records:  # the user's questions were answered
        got = {x.name: x for x in r.runs[0].results}
        assert got["user_errors"].error is None
        assert "P=? [ F (r<10 & ah=2 & out=2) ]" in r.properties.values()
