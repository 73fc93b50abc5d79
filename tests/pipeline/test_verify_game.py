"""`hrc verify` with the game layer (issue 26) on a tiny sweep (2 rounds): every verdict
carries its game verdict, game_verdicts.{csv,md} are written, and a game-only requirement
the game cannot read fails verify naming the reason."""

from __future__ import annotations

import re
from pathlib import Path

import pandas as pd

from generator.model.params import DEFAULT_PARAMS
from generator.pipeline.verify import verify

SWEEP = f"""
[sweep]
name = "tinygame"
engine = "storm"
params = "{DEFAULT_PARAMS}"
properties = ["accuracy.props"]
[grid]
robot = ["high"]
design_mix = [0.5]
x = [0, 2]
p = "design_mix"
[grid.params]
"game.rounds" = [2]
"""

REQ = """// SCOPE: robot=high
"req_acc": R{"c_rate"}>=0.5 [ F "end" ];

// LAYER: game
"req_g": P>=0.5 [ G trust>=1 ];
"""


def test_two_layers_in_verify(tmp_path: Path):
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(SWEEP)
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
        pdf=False,
        figures=False,
    )
    by = {(v.requirement.name, v.point.x): v for v in res.verdicts}
    assert len(by) == 4 and len(res.game) == 4
    acc = by[("req_acc", 0)]
    assert acc.finite_status == "PASS" and acc.game.status == "PASS" and acc.status == "PASS"
    g = by[("req_g", 0)]
    # the finite model holds it (trust >= 1 always), the game cannot read G: game-only -> ERROR
    assert g.finite_status == "PASS" and g.game.status == "UNSUPPORTED"
    assert g.status == "ERROR" and "final state only" in g.message()
    assert res.exit_code == 1
    csv = pd.read_csv(tmp_path / "res" / "tables" / "game_verdicts.csv")
    assert list(csv["verdict"]) == ["PASS", "ERROR", "PASS", "ERROR"]
    assert set(csv["finite_model"]) == {"PASS"}
    md = (tmp_path / "res" / "report" / "report.md").read_text()
    assert "g:PASS" in md and "g:UNSUPPORTED" in md and "LAYER: game" in md
    # the GSN: per requirement a game solution node beside the finite model's, and the
    # game's assumptions (reference robot, test, alpha/beta) as A1
    page = (tmp_path / "res" / "report" / "report.html").read_text()
    svg = page.split('<figure class="gsn">', 1)[1].split("</figure>", 1)[0]
    titles = re.findall(r"<title>([^<]*)</title>", svg)
    assert sum(t.startswith("Sg") for t in titles) == 2
    assert sum(t.startswith("Sn") for t in titles) == 2
    a1 = next(t for t in titles if t.startswith("A1"))
    assert "reference robot" in a1 and "alpha" in a1
