"""When a user changes the model (issue 19), verify on tiny sweeps (2 rounds):

* a robot added to the sweep that no SCOPE covers fails verify, naming the uncovered
  configurations; an OUT_OF_SCOPE declaration makes it pass with a note;
* an XFAIL point that passes (XPASS) fails verify, naming the XFAIL line (file:line);
* after a one-parameter change verify prints what moved, ``hrc diff`` lists the changed
  metrics with old, new and relative change (the values checked against an independent
  forward propagation), and the report shows the same table;
* a report section read from an earlier run with other parameters is marked STALE.
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pandas as pd
import pytest

from generator.cli.main import main
from generator.cli.verify import gate_lines
from generator.errors import PropertyFileError
from generator.model.game import build_tables
from generator.model.params import DEFAULT_PARAMS, load_params
from generator.model.strategies import strategy
from generator.pipeline.evidence import Inputs, write_inputs
from generator.pipeline.verify import verify
from generator.props.requirements import read_requirement_file

SWEEP = """
[sweep]
name = "{name}"
engine = "storm"
params = "{params}"
properties = ["efficiency.props", "accuracy.props", "fatigue.props", "trust.props"]
[grid]
robot = {robots}
design_mix = [0.5]
x = {xs}
p = "design_mix"
[grid.params]
"game.rounds" = [2]
"""

MEDIUM = """
[robots.medium]
description = "a medium robot added by a user"
p_success = { nrm = 0.95, cpx = 0.70 }
"""

REQ = """// RATIONALE: accuracy requirement of the test
// SCOPE: x=0,1,2 robot=high
"req_acc": R{"c_rate"}>=0.9 [ F "end" ];
"""


def _params_with_medium(tmp: Path) -> Path:
    f = tmp / "params_medium.toml"
    f.write_text(DEFAULT_PARAMS.read_text() + MEDIUM)
    return f


def _verify(
    tmp: Path,
    name: str,
    req: str,
    *,
    robots='["high"]',
    xs="[0, 1, 2]",
    params: Path = DEFAULT_PARAMS,
    results: Path | None = None,
    sweep_name: str | None = None,
    **kw,
) -> tuple[int, str, Path]:
    """verify on a tiny sweep: (exit code, the summary lines it prints, results folder).
    ``sweep_name`` and ``results`` of an earlier call: its records are reused."""
    sweep = tmp / f"{name}.toml"
    sweep.write_text(SWEEP.format(name=sweep_name or name, params=params, robots=robots, xs=xs))
    req_file = tmp / f"{name}.props"
    req_file.write_text(req)
    results = results or tmp / f"results_{name}"
    res = verify(
        results=results,
        jobs=1,
        sweep_file=sweep,
        requirements_file=req_file,
        goldens=False,
        belief=False,
        progress=False,
        figures=False,
        pdf=False,
        **kw,
    )
    counts = res.counts()
    lines = [
        f"requirements: {counts.get('PASS', 0)} passed, {counts.get('FAIL', 0)} failed, "
        f"{counts.get('XPASS', 0)} unexpected passes"
    ]
    lines += [v.message() for v in res.verdicts if v.status in ("FAIL", "ERROR", "XPASS")]
    return res.exit_code, "\n".join(lines + gate_lines(res)), results


def _md_block(results: Path, heading: str) -> str:
    md = (results / "report" / "report.md").read_text()
    return md.split(f"## {heading}", 1)[1].split("\n## ", 1)[0]


def test_a_robot_no_scope_covers_fails_verify_naming_its_configurations(tmp_path, capsys):
    params = _params_with_medium(tmp_path)
    code, out, results = _verify(tmp_path, "cov", REQ, robots='["high", "medium"]', params=params)
    assert code == 1
    uncovered = [l.strip() for l in out.splitlines() if l.strip().startswith("UNCOVERED")]
    assert len(uncovered) == 3  # medium x three strategies
    for strat in ("no-trust", "single-round", "multi-round"):
        assert any(f"robot=medium strategy={strat} design_mix=0.5" in l for l in uncovered)
    assert not any("robot=high" in l for l in uncovered)
    assert "3 of 6 swept configurations covered" in out and "3 uncovered" in out
    # the requirement itself holds everywhere in scope: the failure is the coverage gap
    assert "requirements: 3 passed, 0 failed, 0 unexpected passes" in out
    assert "UNCOVERED" in _md_block(results, "Requirement coverage")

    declared = REQ + "\n// OUT_OF_SCOPE robot=medium: prototype robot, certified separately\n"
    code, out, results = _verify(
        tmp_path, "cov_oos", declared, robots='["high", "medium"]', params=params, sweep_name="cov", results=results
    )
    assert code == 0
    notes = [l.strip() for l in out.splitlines() if l.strip().startswith("OUT_OF_SCOPE")]
    assert len(notes) == 3
    assert all("prototype robot, certified separately" in l and "cov_oos.props:5" in l for l in notes)
    assert "0 uncovered" in out
    assert "prototype robot" in _md_block(results, "Requirement coverage")


def test_an_xfail_point_that_passes_fails_verify_naming_the_xfail_line(tmp_path, capsys):
    # accuracy >= 0.9 holds for no-trust at 2 rounds (value in the run's own tables: the
    # XFAIL below is wrong, which verify must say)
    req = REQ.replace('"req_acc"', '// XFAIL (x=0): a reason that no longer holds\n"req_acc"')
    code, out, results = _verify(tmp_path, "xpass", req, xs="[0]")
    metrics = pd.read_csv(results / "tables" / "metrics.csv")
    assert float(metrics["req_acc__value"].iloc[0]) >= 0.9
    assert code == 1
    line = next(l for l in out.splitlines() if l.strip().startswith("XPASS"))
    assert "xpass.props:3" in line  # the XFAIL is on line 3 of the file
    assert "update or remove that XFAIL line" in line
    assert "0 failed, 1 unexpected passes" in out
    req_file = read_requirement_file(Path(tmp_path / "xpass.props"))
    assert [x.line for x in req_file.requirements[0].expected_failures] == [3]


def test_a_misspelt_scope_key_is_an_error_naming_the_line(tmp_path):
    f = tmp_path / "bad.props"
    f.write_text(REQ.replace("robot=high", "robt=high"))
    with pytest.raises(PropertyFileError, match=r"bad\.props:2: unknown key 'robt'"):
        read_requirement_file(f)


P_NEW = 22  # rewards.time.nrm.exec_quit (20 in paper.toml)


def test_diff_after_a_one_parameter_change(tmp_path, capsys, forward):
    # no-trust executes whatever the rewards say, so only the efficiency moves
    new_params = tmp_path / "changed.toml"
    text = DEFAULT_PARAMS.read_text()
    old_block = "[rewards.time.nrm]\nexec_check = 10\nexec_quit = 20\n"
    assert old_block in text
    new_params.write_text(text.replace(old_block, f"[rewards.time.nrm]\nexec_check = 10\nexec_quit = {P_NEW}\n"))
    code, out, results = _verify(tmp_path, "d", REQ, xs="[0]")
    assert code == 0
    baseline = tmp_path / "baseline"
    shutil.copytree(results, baseline)
    # the same sweep with --params: the changed file replaces the sweep file's parameters
    code, out, _ = _verify(tmp_path, "d", REQ, xs="[0]", results=results, params_file=new_params)
    assert code == 0
    assert "results moved:" in out and "efficiency" in out

    # independent values: forward propagation of the 2-round game, old and new rewards
    refs = {}
    for label, params in (("old", load_params()), ("new", load_params(new_params))):
        t = build_tables(params.replace("game.rounds", 2), "high")
        refs[label] = float(forward(t, strategy(t, "no-trust", 0.5), "0.5")["time"])
    rel = (refs["new"] - refs["old"]) / refs["old"]

    assert main(["diff", str(baseline), "--results", str(results)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("1 metric value(s) changed over 1 points")
    table = [l for l in lines if l.lstrip().startswith("efficiency")]
    assert len(table) == 1
    m = re.search(
        r"efficiency\s+robot=high .*strategy=no-trust p=0\.5\b.*?: (\S+) -> (\S+) "
        r"\(([+-][0-9.e+-]+) %\)",
        table[0],
    )
    assert m, table
    assert float(m.group(1)) == pytest.approx(refs["old"], rel=1e-5)
    assert float(m.group(2)) == pytest.approx(refs["new"], rel=1e-5)
    assert float(m.group(3)) == pytest.approx(100 * rel, rel=1e-2)
    assert any("parameters sha256 changed at 1 of 1 points" in l for l in lines)

    assert main(["diff", str(baseline), "--results", str(results), "--csv"]) == 0
    csv = pd.read_csv(__import__("io").StringIO(capsys.readouterr().out))
    assert list(csv["metric"]) == ["efficiency"]
    assert float(csv["relative_%"].iloc[0]) == pytest.approx(100 * rel, rel=1e-6)

    # the report has the same table (same metric, old and new values)
    block = _md_block(results, "What changed")
    rows = [l for l in block.splitlines() if l.startswith("| efficiency")]
    assert len(rows) == 1
    cells = [c.strip() for c in rows[0].strip("|").split("|")]
    assert float(cells[2]) == pytest.approx(refs["old"], rel=1e-5)
    assert float(cells[3]) == pytest.approx(refs["new"], rel=1e-5)


def test_a_section_from_other_parameters_is_marked_stale(tmp_path, capsys):
    results = tmp_path / "results_s"
    beyond = results / "beyond"
    beyond.mkdir(parents=True)
    (beyond / "optimality_gap.md").write_text("| a |\n|---|\n| 1 |\n")
    write_inputs(beyond, Inputs("generator/config/paper.toml", "0" * 64, ()))
    code, out, _ = _verify(tmp_path, "s", REQ, xs="[0]", results=results)
    assert code == 0  # stale evidence is flagged, not a failed requirement
    line = next(l for l in out.splitlines() if l.startswith("STALE: Beyond the paper"))
    assert "parameters sha256 000000000000" in line
    assert load_params().digest()[:12] in line  # the current run's digest
    md = (results / "report" / "report.md").read_text()
    assert "**STALE EVIDENCE**: STALE: Beyond the paper" in md.split("\n## ", 1)[0]
    assert "## Beyond the paper (other runs) [STALE]" in md
    page = (results / "report" / "report.html").read_text()
    assert "<strong>STALE EVIDENCE</strong>: STALE: Beyond the paper" in page
    assert "Beyond the paper (other runs) [STALE]</h2>" in page
    # recorded with the current digest, the same section is current
    write_inputs(beyond, Inputs("generator/config/paper.toml", load_params().digest(), ()))
    code, out, _ = _verify(tmp_path, "s", REQ, xs="[0]", results=results)
    assert "STALE" not in out
    inputs = json.loads((results / "tables" / "inputs.json").read_text())
    assert inputs["params_digest"] == load_params().digest()
