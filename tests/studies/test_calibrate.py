"""Calibration (issue 17): the objective by hand (sign disagreement, near-zero cells,
lexicographic order), admissibility (the paper's worked example, stochastic rows, monotone
fatigue), the calibrated file's text edits, and a 2-evaluation run that writes every output
and resumes from the cache."""

from __future__ import annotations

import csv
import math
import re
import tomllib
from fractions import Fraction
from pathlib import Path

import pytest

from generator.model.params import load_params
from generator.paths import CONFIG, DEFAULT_PARAMS
from generator.studies.calibrate import calibrate
from generator.studies.calibrate.admissible import admissibility, check_admissible, fatigue_monotone
from generator.studies.calibrate.admissible import _rows_ok
from generator.studies.calibrate.config import CalibrationError, Objective, load_calibration
from generator.studies.calibrate.objective import paper_value, score, score_cell
from generator.studies.calibrate.params_file import set_value
from generator.studies.calibrate.search import _lookup

OBJ = Objective(
    near_zero=0.05, disagree_penalty=5.3, big=1000.0, weights={"efficiency": 1.0, "fatigue": 1.0, "accuracy": 1.0}
)
FAT = ("fatigue", "no-trust", 0.9)  # paper +78.64 (Table 4)
ACC = ("accuracy", "single-round", 0.1)  # paper +0.09 (Table 5)


def test_paper_values_are_the_tables():
    assert paper_value(FAT) == 78.64 and paper_value(ACC) == 0.09


def test_objective_agreeing_cell_is_the_squared_log_ratio():
    s = score_cell(FAT, 2 * 78.64, OBJ)
    assert s.agrees and s.term == pytest.approx(math.log(2) ** 2, rel=1e-12)
    assert score_cell(FAT, 78.64, OBJ).term == 0


def test_objective_sign_disagreement_costs_the_penalty_plus_distance():
    s = score_cell(FAT, -78.64, OBJ)  # wrong side, same size
    assert not s.agrees and s.term == pytest.approx(5.3 + math.log(2) ** 2, rel=1e-12)
    far = score_cell(FAT, -3 * 78.64, OBJ)
    assert far.term == pytest.approx(5.3 + math.log(4) ** 2, rel=1e-12) and far.term > s.term


def test_objective_near_zero_cell_has_no_sign_and_stays_finite():
    s = score_cell(ACC, 0.04, OBJ)  # right sign, but below 0.05 points
    assert not s.agrees and s.term == pytest.approx(5.3 + math.log1p(0.04 / 0.09) ** 2)
    z = score_cell(ACC, 0.0, OBJ)
    assert not z.agrees and z.term == pytest.approx(5.3)
    # the magnitude floor: ours 0.06 against paper 0.09 is ln(0.06/0.09)^2
    assert score_cell(ACC, 0.06, OBJ).term == pytest.approx(math.log(0.06 / 0.09) ** 2)


def test_objective_is_lexicographic_and_missing_cells_are_infinite():
    cells = [FAT, ACC]
    one_sign_close = score({FAT: 78.64, ACC: -0.09}, cells, OBJ)
    two_signs_far = score({FAT: 78.64 * 50, ACC: 0.09 * 50}, cells, OBJ)
    assert (one_sign_close.signs, two_signs_far.signs) == (1, 2)
    assert two_signs_far.objective < one_sign_close.objective
    assert two_signs_far.objective == pytest.approx(math.log(50) ** 2)
    assert one_sign_close.objective == pytest.approx(1000 + (0 + 5.3 + math.log(2) ** 2) / 2)
    assert score({FAT: 1.0}, cells, OBJ).objective == math.inf
    # median |ln ratio| over both cells: |ln 50| each
    assert two_signs_far.median_abs_log == pytest.approx(math.log(50))


def test_objective_weights_per_table():
    w = Objective(0.05, 5.3, 1000.0, {"efficiency": 1.0, "fatigue": 3.0, "accuracy": 1.0})
    s = score({FAT: 2 * 78.64, ACC: 0.09}, [FAT, ACC], w)
    assert s.magnitude == pytest.approx(3 * math.log(2) ** 2 / 4)


def test_objective_median_magnitude_is_the_reported_median():
    med = Objective(0.05, 5.3, 1000.0, {"efficiency": 1.0, "fatigue": 3.0, "accuracy": 1.0}, magnitude="median")
    eff = ("efficiency", "no-trust", 0.9)
    ours = {FAT: 2 * 78.64, ACC: 0.09 * 8, eff: -paper_value(eff)}  # x2, x8, wrong sign x1
    s = score(ours, [FAT, ACC, eff], med)
    # |ln ratio| per cell, whatever the sign: ln 2, ln 8, 0 -> median ln 2 (weights unused)
    assert s.median_abs_log == pytest.approx(math.log(2))
    assert s.magnitude == s.median_abs_log
    assert s.signs == 2 and s.objective == pytest.approx(1000 + math.log(2))


def test_unknown_magnitude_is_rejected(tmp_path):
    cfg = _tiny(tmp_path)
    cfg.write_text(cfg.read_text() + '[objective]\nmagnitude = "mode"\n')
    with pytest.raises(
        CalibrationError,
        match=r"cal\.toml: key 'objective.magnitude': "
        r"expected one of mean_square, median, got 'mode'",
    ):
        load_calibration(cfg)


def test_default_parameters_are_admissible():
    assert check_admissible(load_params()) == []


def test_admissibility_rejects_a_candidate_that_breaks_the_worked_example():
    # lambda = 0.005: at fatigue 2, exec (0.3*6*(1-0.01) + 0.7*20 = 15.78) loses to quit
    # (16*(1-0.01) = 15.84), so the single-round strategy quits: P(exec) = 0, not 0.71
    _, reasons = admissibility(load_params(), (("fatigue.lambda", 0.005),))
    assert reasons == ["worked example: P(exec | estimate 5, fatigue 2) = 0.00, the paper has 0.71"]
    _, reasons = admissibility(load_params(), (("human.k", 1.2),))  # S(3.65-6) = 0.087
    assert any("predicted P(check | estimate 5) = 0.087" in r for r in reasons)


def test_admissibility_rejects_a_fatigue_chain_that_never_rises():
    # t_half 39, k_work 0.48: one round of work from rest adds
    # F_max*(S(0.48*(1-39.2)) - S(-0.48*39.2)) = 4e-8, far below a 1/1000 rounding step of a level
    _, reasons = admissibility(load_params(), (("fatigue.t_half", 39.2), ("fatigue.k_work", 0.48)))
    assert reasons == [
        "fatigue never rises: one round of work from level 0 stays at level 0 (the first increment rounds to 0)"
    ]


def test_admissibility_reports_the_parameter_files_own_errors():
    params, reasons = admissibility(load_params(), (("fatigue.lambda", 0.2),))
    assert params is None and "lambda*F_max < 1" in reasons[0]


def test_rows_must_be_stochastic_and_fatigue_monotone():
    out: list[str] = []
    _rows_ok("m", [(Fraction(1, 2), Fraction(1, 2)), (Fraction(1, 2), Fraction(1, 3))], out)
    assert out == ["m row 1: sums to 0.8333333333333334, not 1"]
    p = load_params()
    one = Fraction(1)  # work from level 2 goes down to 1: the wrong way
    down = {"work": ({1: one}, {1: one}, {1: one}), "rest": ({0: one}, {0: one}, {1: one})}
    assert fatigue_monotone(p, down) == ["fatigue work table moves the level the wrong way"]


def test_set_value_edits_plain_and_inline_keys():
    text = DEFAULT_PARAMS.read_text()
    t = set_value(text, "human.c.nrm", 1.5, "[fitted] x")
    t = set_value(t, "fatigue.lambda", 0.04, "[fitted] y")
    t = set_value(t, "robots.high.p_success.nrm", 0.9, "[fitted] z")
    tmp = tomllib.loads(t)
    assert tmp["human"]["c"] == {"nrm": 1.5, "cpx": 3.65}
    assert tmp["fatigue"]["lambda"] == 0.04
    assert tmp["robots"]["high"]["p_success"] == {"nrm": 0.9, "cpx": 0.80}
    assert tmp["robots"]["low"]["p_success"]["nrm"] == 0.90
    with pytest.raises(CalibrationError):
        set_value(text, "fatigue.no_such_key", 1, "x")


def test_shipped_calibration_file_loads():
    cfg = load_calibration(CONFIG / "calibration.toml")
    assert len(cfg.cells()) == 30 and cfg.budget.seed == 17
    base = load_params(cfg.params_file)
    for p in cfg.free:  # every default inside its bounds, every bound a valid value
        assert p.lo <= _lookup(base, p.key) <= p.hi, p.key
        assert admissibility(base, ((p.key, p.lo),))[0] is not None


def _tiny(tmp_path: Path) -> Path:
    cfg = tmp_path / "cal.toml"
    cfg.write_text(f"""
[calibration]
params = "{DEFAULT_PARAMS}"
properties = "{CONFIG / "calibration.props"}"
[fixed]
"game.rounds" = 3
[target]
mixes = [0.9]
[budget]
seed = 3
screen = 1
local = 0
sensitivity = false
[free."fatigue.lambda"]
lo = 0.008
hi = 0.09
reason = "test"
[free."human.c.nrm"]
lo = 0.5
hi = 4.5
reason = "test"
""")
    return cfg


def test_two_evaluation_run_writes_outputs_and_resumes(tmp_path):
    cfg, out, params_out = _tiny(tmp_path), tmp_path / "out", tmp_path / "calibrated.toml"
    first = calibrate(cfg, out=out, params_out=params_out, jobs=1, progress=False)
    assert [e.phase for e in first.evaluations] == ["default", "screen"]
    assert all(e.ok for e in first.evaluations)
    assert first.points_run + first.points_cached == 6  # 2 evaluations x 3 points
    for name in (
        "README.md",
        "cells.csv",
        "cells.md",
        "evaluations.csv",
        "conflicts.csv",
        "sensitivity.csv",
        "trace.png",
        "trace.svg",
    ):
        assert (out / name).exists(), name
    rows = list(csv.DictReader((out / "evaluations.csv").open()))
    assert [r["phase"] for r in rows] == ["default", "screen"]
    # the calibrated file: fitted values marked, loads, admissible, equals the best candidate
    text = params_out.read_text()
    assert text.count("[fitted]") >= 2 + 1  # header + two keys
    cal = load_params(params_out)
    assert check_admissible(cal) == []
    best = dict(first.best.values) or {"fatigue.lambda": 0.03, "human.c.nrm": 2.65}
    assert cal.fatigue.lam == best["fatigue.lambda"] and cal.rounds == 3
    assert cal.human.c["nrm"] == best["human.c.nrm"]
    # rerun: every point from the cache, same scores
    again = calibrate(cfg, out=out, params_out=params_out, jobs=1, progress=False)
    assert again.points_run == 0 and again.points_cached == 6
    assert [e.objective for e in again.evaluations] == [e.objective for e in first.evaluations]


@pytest.mark.parametrize(
    "key, line", [("robots.high.p_success.cpx", 40), ("game.rounds", 13), ("rewards.time.cpx.exec_check", 24)]
)
def test_a_paper_stated_value_cannot_be_freed(tmp_path, key, line):
    """paper.toml marks these [paper] (on the line; per entry of an inline table; by the
    section's comment block, continued by its sibling section): freeing one is an error
    naming the calibration key and the parameter file's line."""
    cfg = _tiny(tmp_path)
    cfg.write_text(cfg.read_text() + f'[free."{key}"]\nlo = 0.1\nhi = 0.9\nreason = "t"\n')
    with pytest.raises(
        CalibrationError,
        match=rf"cal\.toml: key 'free\.{re.escape(key)}': "
        rf"paper\.toml:{line} marks it \[paper\]",
    ):
        load_calibration(cfg)


def test_paper_stated_reads_entries_and_sections():
    from generator.model.param_sources import paper_stated

    stated = paper_stated(DEFAULT_PARAMS)
    assert "robots.high.p_success.cpx" in stated  # "[paper] cpx 0.80 ...; nrm [chosen]"
    assert "robots.high.p_success.nrm" not in stated
    assert "human.c.cpx" not in stated  # [chosen] (fits the worked example)
    assert {f"rewards.time.{t}.{k}" for t in ("nrm", "cpx") for k in ("exec_check", "exec_quit", "quit_rexec")} <= set(
        stated
    )
    # every key of the shipped calibration's [free] table is one the paper is silent on
    assert not {p.key for p in load_calibration(CONFIG / "calibration.toml").free} & set(stated)


TAGGED = """# Strategy [paper]
[strategy]
grid_step = 0.01

[numerics]
x = 1   # no tag
arr = [
  [0.1, 0.9],
  [0.2, 0.8],
]  # [paper] a table
s = "a # not a comment"  # [chosen]

[rewards.time.nrm]  # Table 1 [paper]
a = 1

[rewards.time.cpx]
c = 3
"""


def test_source_tags_follow_sections_arrays_and_strings(tmp_path):
    """A top-level section does not inherit the previous one's tags; a dotted sibling
    does; a header-line comment tags its section; a multi-line array's tag on its closing
    line counts; a # inside a string is not a comment."""
    from generator.model.param_sources import paper_stated, sources, unread_keys

    f = tmp_path / "p.toml"
    f.write_text(TAGGED)
    assert sorted(paper_stated(f)) == ["numerics.arr", "rewards.time.cpx.c", "rewards.time.nrm.a", "strategy.grid_step"]
    src = sources(f)
    assert src["numerics.x"].tags == frozenset() and src["numerics.arr"].line == 7
    assert src["numerics.s"].tags == {"chosen"}
    assert unread_keys(f) == set()


def test_a_key_the_reader_cannot_place_is_not_freed(tmp_path):
    """Fail closed: a dotted or quoted key (valid TOML the source reader does not parse)
    cannot be freed, since its [paper] tag cannot be read."""
    from generator.model.param_sources import unread_keys

    params = tmp_path / "p.toml"
    params.write_text(
        DEFAULT_PARAMS.read_text().replace("k_work = 0.15         # [chosen]", '"k_work" = 0.15       # [paper] (test)')
    )
    assert unread_keys(params) == {"fatigue.k_work"}
    cfg = _tiny(tmp_path)
    cfg.write_text(
        cfg.read_text().replace(f'params = "{DEFAULT_PARAMS}"', f'params = "{params}"')
        + '[free."fatigue.k_work"]\nlo = 0.1\nhi = 0.2\nreason = "t"\n'
    )
    with pytest.raises(
        CalibrationError,
        match=r"key 'free\.fatigue\.k_work': cannot find the "
        r"line that declares it in p\.toml",
    ):
        load_calibration(cfg)
