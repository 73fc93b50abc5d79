"""Machine-readable outputs and their provenance (issue 19): ``hrc strategy --csv`` and
``--json`` carry robot, model, parameter file and its digest; a closed pipe ends quietly;
a physically impossible parameter is one line, not a traceback; ``hrc sweep --params``
replaces the sweep file's parameters; ``hrc diff`` with no usable baseline says why."""

from __future__ import annotations

import csv
import io
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from generator.cli.main import main
from generator.model.params import DEFAULT_PARAMS, load_params

ROOT = Path(__file__).resolve().parents[2]


def test_strategy_csv_gives_the_papers_worked_example(capsys):
    # paper Sec. 5.2: single-round at trust estimate 5, fatigue 2 on a complex task:
    # P(exec) = 0.71, P(quit) = 0.29
    assert (
        main(["strategy", "--model", "single-round", "--task", "cpx", "--trust", "5", "--fatigue", "2", "--csv"]) == 0
    )
    rows = list(csv.DictReader(io.StringIO(capsys.readouterr().out)))
    assert len(rows) == 1
    r = rows[0]
    assert (r["robot"], r["model"], r["task"]) == ("high", "single-round", "cpx")
    assert float(r["p_exec"]) == pytest.approx(0.71) and float(r["p_quit"]) == pytest.approx(0.29)
    assert r["params_file"] == str(DEFAULT_PARAMS)
    assert r["params_digest"] == load_params().digest()
    # the whole table: 2 tasks x 7 estimates x 11 fatigue levels (paper.toml: resolution 1,
    # levels 10)
    assert main(["strategy", "--model", "no-trust", "--csv"]) == 0
    assert len(list(csv.DictReader(io.StringIO(capsys.readouterr().out)))) == 2 * 7 * 11


def test_strategy_json_names_its_parameter_file_and_digest(tmp_path, capsys):
    same = tmp_path / "copy.toml"
    same.write_text(DEFAULT_PARAMS.read_text())
    changed = tmp_path / "changed.toml"
    changed.write_text(DEFAULT_PARAMS.read_text().replace("k_work = 0.15", "k_work = 0.2"))
    out = {}
    for f in (same, changed):
        assert main(["strategy", "--model", "multi-round", "--params", str(f), "--json"]) == 0
        out[f] = json.loads(capsys.readouterr().out)
    for f, data in out.items():
        assert (data["robot"], data["model"], data["params_file"]) == ("high", "multi-round", str(f))
        assert data["design_task_mix"] == 0.5
    # the digest is of the values: a copy has the default's, a changed value another one
    assert out[same]["params_digest"] == load_params().digest()
    assert out[changed]["params_digest"] != out[same]["params_digest"]


def test_a_closed_pipe_ends_quietly():
    # the reader is gone before hrc writes (what `hrc strategy --json | head` ends as)
    r, w = os.pipe()
    os.close(r)
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "generator.cli.main", "strategy", "--model", "no-trust", "--json"],
            stdout=w,
            stderr=subprocess.PIPE,
            text=True,
            cwd=ROOT,
            timeout=120,
        )
    finally:
        os.close(w)
    assert "Traceback" not in proc.stderr and "BrokenPipe" not in proc.stderr, proc.stderr
    assert proc.returncode == 141


def test_an_impossible_parameter_is_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(DEFAULT_PARAMS.read_text().replace("k_work = 0.15", "k_work = 1.5e9"))
    assert main(["strategy", "--model", "no-trust", "--params", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "'fatigue.k_work'" in err[0] and str(bad) in err[0]


SWEEP = f"""
[sweep]
name = "pp"
params = "{DEFAULT_PARAMS}"
properties = ["efficiency.props"]
[grid]
robot = ["high"]
design_mix = [0.5]
x = [0]
[grid.params]
"game.rounds" = [2]
"""


def test_sweep_params_replaces_the_sweep_files_parameters(tmp_path, capsys):
    f = tmp_path / "pp.toml"
    f.write_text(SWEEP)
    other = tmp_path / "other.toml"
    other.write_text(DEFAULT_PARAMS.read_text().replace("exec_quit = 20\n", "exec_quit = 22\n", 1))
    res = tmp_path / "res"
    assert main(["sweep", str(f), "--results", str(res), "--jobs", "1", "--params", str(other)]) == 0
    capsys.readouterr()
    rec = json.loads(next((res / "records" / "pp").glob("*.json")).read_text())
    assert rec["params_file"] == "other.toml"
    assert rec["params_digest"] == load_params(other).replace("game.rounds", 2).digest()
    inputs = json.loads((res / "tables" / "inputs.json").read_text())
    assert inputs["params_digest"] == load_params(other).digest()
    assert main(["sweep", str(f), "--results", str(res), "--params", str(tmp_path / "missing.toml")]) == 2
    assert "missing.toml" in capsys.readouterr().err


def test_diff_without_a_baseline_says_why(tmp_path, capsys):
    assert main(["diff", "--results", str(tmp_path)]) == 2
    assert "no current metrics table" in capsys.readouterr().err
    (tmp_path / "tables").mkdir()
    (tmp_path / "tables" / "metrics.csv").write_text("robot,strategy,p,efficiency\nhigh,no-trust,0.5,1\n")
    # a folder git does not hold is compared with the committed paper results (issue 25)
    assert main(["diff", "--results", str(tmp_path)]) == 0
    assert "HEAD:results/tables/metrics.csv (the committed paper results)" in capsys.readouterr().out
    assert main(["diff", "nosuchrev", "--results", str(tmp_path)]) == 2
    assert "not a file, a results folder or a git revision" in capsys.readouterr().err
