"""A requirement that does not parse is a requirement with an error (an ERROR verdict in
verify), never a property that disappears -- and it does not swallow the requirements
after it. Positions are counted by hand from the file text below."""

from __future__ import annotations

from pathlib import Path

from generator.props.files import read_properties
from generator.props.requirements import read_requirement_file

FILE = """// RATIONALE: accuracy
"req_ok": R{"c_rate"}>=0.9 [ F "end" ];
// RATIONALE: broken on purpose
"req_broken": P>=0.5 [ F (fa>=8 ];
"req_after": P>=0.2 [ F "end" ];
"req_const": P>=K [ F "end" ];
"req_range": P>=1.5 [ F "end" ];
"value_only": R{"time"}=? [ F "end" ];
"""


def _reqs(tmp_path: Path):
    f = tmp_path / "requirements.props"
    f.write_text(FILE)
    return f, {r.name: r for r in read_requirement_file(f).requirements}


def test_an_unclosed_bracket_ends_at_its_semicolon(tmp_path):
    f = tmp_path / "p.props"
    f.write_text(FILE)
    props = {p.name: p for p in read_properties(path=f)}
    # on main the open "(" made req_broken swallow every line after it (one property)
    assert list(props) == ["req_ok", "req_broken", "req_after", "req_const", "req_range", "value_only"]
    assert props["req_broken"].text == "P>=0.5 [ F (fa>=8 ]"
    assert props["req_after"].line == 5


def test_a_syntax_error_is_a_requirement_with_file_line_column(tmp_path):
    f, reqs = _reqs(tmp_path)
    err = reqs["req_broken"].error
    # line 4; the formula starts at column 15 and its "]" is the 19th character: column 33
    assert err is not None and err.startswith(f"{f}:4:33: req_broken: syntax error")
    assert "expecting ')'" in err
    assert reqs["req_broken"].rationale == "broken on purpose"
    assert reqs["req_ok"].error is None and reqs["req_after"].error is None
    assert (reqs["req_after"].op, reqs["req_after"].bound) == (">=", 0.2)


def test_a_bound_that_is_not_a_number_or_out_of_range_is_an_error(tmp_path):
    f, reqs = _reqs(tmp_path)
    assert reqs["req_const"].error == (f"{f}:6: req_const: the bound 'K' is not a number (an undefined constant?)")
    assert reqs["req_range"].error == f"{f}:7: req_range: probability bound 1.5 is outside [0, 1]"
    assert "value_only" not in reqs  # no bound: not a requirement (as before)


def test_accept_inconclusive_lines_are_read_with_their_condition(tmp_path):
    from generator.pipeline.records import Point

    f = tmp_path / "r.props"
    f.write_text(
        "// ACCEPT_INCONCLUSIVE (robot=high,x=2): decided by the game later\n"
        '"req_a": R{"c_rate"}>=0.9 [ F "end" ];\n'
        "// ACCEPT_INCONCLUSIVE: every point\n"
        '"req_b": R{"c_rate"}>=0.9 [ F "end" ];\n'
    )
    a, b = read_requirement_file(f).requirements
    assert a.accepted(Point("high", 0.5, 2, 0.5)).reason == "decided by the game later"
    assert a.accepted(Point("high", 0.5, 2, 0.5)).line == 1
    assert a.accepted(Point("low", 0.5, 2, 0.5)) is None
    assert a.accepted(Point("high", 0.5, 1, 0.5)) is None
    assert b.accepted(Point("low", 0.1, 0, 0.1)).line == 3
