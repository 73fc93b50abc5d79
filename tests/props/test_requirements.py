"""The requirements file (issue 19): XFAIL and OUT_OF_SCOPE lines keep their file:line,
malformed or misspelt lines are errors naming the line, coverage per swept configuration
(hand-made records: no engine), and constant suggestions inside the model's own range."""

from __future__ import annotations

from pathlib import Path

import pytest

from generator.cli.main import main
from generator.errors import PropertyFileError
from generator.paths import MODELS, REQUIREMENTS_FILE
from generator.pipeline.records import Point, Record
from generator.props.constants import suggest_value
from generator.props.coverage import coverage
from generator.props.requirements import read_requirement_file

REQ = """// header comment
// OUT_OF_SCOPE robot=medium x=0: no-trust is the baseline, not certified

// RATIONALE: r
// SCOPE: x=1,2 robot=high,medium
// XFAIL (robot=medium,p=0.1): the medium robot is checked most rounds
"req": R{"c_rate"}>=0.9 [ F "end" ];
"""


def _rec(robot: str, x: int, p: float, dm: float = 0.5, **over) -> Record:
    return Record("t", Point(robot, dm, x, p, tuple(sorted(over.items()))), "ok", "test")


def test_lines_keep_their_locations(tmp_path):
    f = tmp_path / "r.props"
    f.write_text(REQ)
    doc = read_requirement_file(f)
    (req,) = doc.requirements
    assert req.scope == {"x": ("1", "2"), "robot": ("high", "medium")}
    assert [(x.line, x.reason) for x in req.expected_failures] == [(6, "the medium robot is checked most rounds")]
    assert req.xfail == (({"robot": "medium", "p": "0.1"}, "the medium robot is checked most rounds"),)
    assert req.expected_failure(Point("medium", 0.5, 1, 0.1)).location.endswith("r.props:6")
    assert req.expected_failure(Point("medium", 0.5, 1, 0.5)) is None
    (oos,) = doc.out_of_scope
    assert oos.line == 2 and oos.condition.text() == "robot=medium x=0"


@pytest.mark.parametrize(
    "bad, where, what",
    [
        ("// SCOPE: x=1,2 robt=high", 5, "unknown key 'robt'"),
        ("// XFAIL robot=medium: no parentheses", 6, "expected '// XFAIL (key=value,...): reason'"),
        ("// OUT_OF_SCOPE robot=medium", 2, "expected '// OUT_OF_SCOPE key=value ...: reason'"),
    ],
)
def test_a_malformed_line_names_file_and_line(tmp_path, bad, where, what):
    lines = REQ.splitlines()
    lines[where - 1] = bad
    f = tmp_path / "r.props"
    f.write_text("\n".join(lines) + "\n")
    with pytest.raises(PropertyFileError) as info:
        read_requirement_file(f)
    assert f"r.props:{where}: " in str(info.value) and what in str(info.value)


def test_coverage_per_configuration(tmp_path):
    f = tmp_path / "r.props"
    f.write_text(REQ)
    doc = read_requirement_file(f)
    records = [_rec(r, x, p) for r in ("high", "medium", "low") for x in (0, 1) for p in (0.5, 0.1)]
    cov = coverage(doc, records)
    status = {(c.configuration.robot, c.configuration.strategy): c.status for c in cov.configurations}
    assert status == {
        ("high", "no-trust"): "UNCOVERED",
        ("high", "single-round"): "COVERED",
        ("medium", "no-trust"): "OUT_OF_SCOPE",
        ("medium", "single-round"): "COVERED",
        ("low", "no-trust"): "UNCOVERED",
        ("low", "single-round"): "UNCOVERED",
    }
    assert not cov.ok and len(cov.uncovered) == 3
    msg = next(c for c in cov.uncovered if c.configuration.robot == "high").message()
    assert msg.startswith("UNCOVERED robot=high strategy=no-trust design_mix=0.5 (p=0.5, 0.1)")
    excused = cov.out_of_scope[0]
    assert "no-trust is the baseline" in excused.message() and "r.props:2" in excused.message()
    # a parameter set is part of the configuration; a SCOPE on a dotted parameter selects it
    doc2 = read_requirement_file(
        _write(tmp_path, REQ.replace("// SCOPE: x=1,2 robot=high,medium", "// SCOPE: fatigue.k_work=0.1"))
    )
    cov2 = coverage(
        doc2, [_rec("high", 1, 0.5, **{"fatigue.k_work": 0.1}), _rec("high", 1, 0.5, **{"fatigue.k_work": 0.2})]
    )
    assert [c.status for c in cov2.configurations] == ["COVERED", "UNCOVERED"]
    assert "fatigue.k_work=0.2" in cov2.uncovered[0].message()


def _write(tmp: Path, text: str) -> Path:
    f = tmp / "r2.props"
    f.write_text(text)
    return f


def test_the_shipped_requirements_cover_the_papers_configurations():
    doc = read_requirement_file(REQUIREMENTS_FILE)
    records = [_rec(r, x, dm, dm) for r in ("high", "low") for x in (0, 1, 2) for dm in (0.9, 0.7, 0.5, 0.3, 0.1)]
    assert coverage(doc, records).ok


def test_constant_suggestions_stay_in_the_models_range(capsys):
    # the DTMC's strategy switch x is compared with 0, 1, 2 only: suggest 0, never 3
    model = MODELS / "hrc_high_p0.5.pm"
    text = model.read_text()
    assert suggest_value("x", "int", text) == "0"
    assert suggest_value("p", "double", text) == "0.5"
    assert suggest_value("N", "int", "module m s : [0..N] init 0; endmodule") == "1"
    assert suggest_value("k", "int", "formula f = k>=4 ? 1 : 0;") == "4"
    assert main(["check", str(model), str(REQUIREMENTS_FILE), "--test"]) == 2
    err = capsys.readouterr().err
    assert "--const x=0 " in err


def test_an_xfail_line_can_name_the_parameter_set(tmp_path):
    """``params=paper`` scopes an expectation to the sweeps that read paper.toml: a record of
    another parameter file (the calibrated set) is judged without it, so its pass is a PASS,
    not an XPASS; a record whose file is unknown never matches a ``params`` item."""
    from generator.pipeline.verdicts import evaluate
    from generator.engines.base import CheckRun, PropertyResult

    f = _write(tmp_path, REQ.replace("// XFAIL (robot=medium,p=0.1)", "// XFAIL (params=paper,robot=medium,p=0.1)"))
    (req,) = read_requirement_file(f).requirements
    pt = Point("medium", 0.5, 1, 0.1)
    assert req.expected_failure(pt, "paper.toml").line == 6
    assert req.expected_failure(pt, "/any/folder/paper.toml") is not None
    assert req.expected_failure(pt, "paper_calibrated.toml") is None
    assert req.expected_failure(pt, None) is None

    def res(name, value):
        return PropertyResult(name, "", value, None, None, None, "numeric", None, 0.0)

    run = CheckRun("storm", "t", {}, 1, 1, None, None, 0.0, (res("req", True), res("req__value", 0.95)))
    recs = [
        Record("t", pt, "ok", "test", runs=(run,), params_file=name) for name in ("paper.toml", "paper_calibrated.toml")
    ]
    assert [v.status for v in evaluate([req], recs)] == ["XPASS", "PASS"]
    # and a SCOPE on the parameter set selects its records only (coverage follows it)
    doc = read_requirement_file(
        _write(tmp_path, REQ.replace("// SCOPE: x=1,2 robot=high,medium", "// SCOPE: params=paper_calibrated"))
    )
    recs = [
        Record("t", Point("high", 0.5, 1, 0.5), "ok", "test", params_file=name)
        for name in ("paper.toml", "paper_calibrated.toml")
    ]
    cov = coverage(doc, recs[:1])
    assert [c.status for c in cov.configurations] == ["UNCOVERED"]
    assert [c.status for c in coverage(doc, recs[1:]).configurations] == ["COVERED"]


def test_coverage_keeps_each_parameter_files_records_apart(tmp_path):
    """The same point swept from two parameter files is two configurations: a SCOPE on
    params=paper covers the paper.toml one and not the other, in either record order."""
    doc = read_requirement_file(
        _write(tmp_path, REQ.replace("// SCOPE: x=1,2 robot=high,medium", "// SCOPE: params=paper"))
    )
    recs = [
        Record("t", Point("high", 0.5, 1, 0.5), "ok", "test", params_file=name)
        for name in ("paper.toml", "paper_calibrated.toml")
    ]
    for order in (recs, recs[::-1]):
        status = {c.configuration.params_file: c.status for c in coverage(doc, order).configurations}
        assert status == {"paper.toml": "COVERED", "paper_calibrated.toml": "UNCOVERED"}
