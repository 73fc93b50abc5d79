"""``--engine both`` fails when PRISM disagrees with Storm, names the property and both
values, and keeps both runs in the record; the engine rule (command line over sweep file).

PRISM here is a stand-in script (tests/conftest.py ``fake_prism``) whose answers the test
chooses, so these run with or without a real PRISM. Storm's values are derived by hand:
on the 2-round game every path reaches "end" (P = 1) and ``F "end" & false`` is impossible
(P = 0); on tests/corpus/chain3.pm at p = 1/2 the expected steps are (1+p)/p^2 = 6.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from generator.cli.main import main
from generator.model.params import DEFAULT_PARAMS
from generator.pipeline.records import Record, read_records
from generator.pipeline.sweep import load_sweep, with_engine

CORPUS = Path(__file__).resolve().parents[1] / "corpus"

PROPS = '"terminates": P=? [ F "end" ];\n"never": P=? [ F "end" & false ];\n'


def _sweep_file(tmp_path: Path, engine: str | None = None) -> Path:
    props = tmp_path / "two.props"
    props.write_text(PROPS)
    line = f'engine = "{engine}"\n' if engine else ""
    f = tmp_path / "both.toml"
    f.write_text(f"""
[sweep]
name = "both"
{line}params = "{DEFAULT_PARAMS}"
properties = ["{props}"]
[grid]
robot = ["high"]
design_mix = [0.5]
x = [1]
[grid.params]
"game.rounds" = [2]
""")
    return f


def _records(results: Path) -> list[Record]:
    return read_records(results / "records" / "both")


@pytest.mark.parametrize(
    "wrong, shown",
    [
        ("0.5", "prism=0.5"),
        ("Error: Iterative method did not converge", "prism=Error: Iterative method did not converge"),
    ],
)
def test_sweep_both_fails_on_a_wrong_prism_value(tmp_path, capsys, fake_prism, wrong, shown):
    fake_prism({"terminates": "1.0", "never": wrong})
    code = main(
        ["sweep", str(_sweep_file(tmp_path)), "--engine", "both", "--results", str(tmp_path / "r"), "--jobs", "1"]
    )
    out = capsys.readouterr().out
    assert code == 1
    failed = [line for line in out.splitlines() if "FAILED" in line]
    assert len(failed) == 1 and "engines disagree on never" in failed[0]
    assert "storm=0" in failed[0] and shown in failed[0]
    [rec] = _records(tmp_path / "r")
    assert not rec.ok and rec.engines == ("storm", "prism")  # both runs kept in the error record
    bad = [c for c in rec.cross_check if c.status == "mismatch"]
    assert [c.property for c in bad] == ["never"] and dict(bad[0].values)["storm"] == "0"
    assert [c.status for c in rec.cross_check if c.property == "terminates"] == ["agree"]


def test_sweep_both_agreeing_keeps_both_runs_and_the_outcome(tmp_path, capsys, fake_prism):
    fake_prism({"terminates": "1.0", "never": "0.0"})
    code = main(
        ["sweep", str(_sweep_file(tmp_path)), "--engine", "both", "--results", str(tmp_path / "r"), "--jobs", "1"]
    )
    assert code == 0, capsys.readouterr().out
    [rec] = _records(tmp_path / "r")
    assert rec.ok and rec.engines == ("storm", "prism")
    assert rec.run_of("prism").engine_version == "PRISM 4.10.2-dev"
    assert rec.run_of("prism").precision.startswith("PRISM -explicit -relative -epsilon 1e-10")
    assert rec.run_of("storm").precision.startswith("batched forward pass on the model built by Storm:")
    assert [c.status for c in rec.cross_check] == ["agree", "agree"]
    assert max(c.rel_diff or 0.0 for c in rec.cross_check) <= 1e-12  # Storm: 1 - 1e-16 for "terminates"


def test_engine_rule_command_line_overrides_the_file_only_when_given(tmp_path, capsys, fake_prism):
    fake_prism({"terminates": "1.0", "never": "0.0"})
    f = _sweep_file(tmp_path, engine="prism")
    spec = load_sweep(f)
    assert with_engine(spec, None).engine == "prism" and with_engine(spec, "storm").engine == "storm"
    assert main(["sweep", str(f), "--results", str(tmp_path / "r"), "--jobs", "1"]) == 0
    [rec] = _records(tmp_path / "r")
    assert rec.engines == ("prism",)  # the file's engine, not a CLI default


def _check_props(tmp_path: Path) -> Path:
    f = tmp_path / "chain.props"
    f.write_text('"reach": P=? [ F "goal" ]\n"steps": R{"steps"}=? [ F "goal" ]\n')
    return f


@pytest.mark.parametrize("wrong, shown", [("7.0", "prism=7"), ("Error: boom", "prism=Error: boom")])
def test_check_both_fails_on_a_wrong_prism_value(tmp_path, capsys, fake_prism, wrong, shown):
    fake_prism({"reach": "1.0", "steps": wrong})
    code = main(
        ["check", str(CORPUS / "chain3.pm"), str(_check_props(tmp_path)), "--engine", "both", "--const", "p=0.5"]
    )
    err = capsys.readouterr().err
    assert code == 1
    line = next(x for x in err.splitlines() if "disagree" in x)
    assert "steps at p=0.5" in line and "storm=6" in line and shown in line


def test_check_both_agrees_with_the_right_values(tmp_path, capsys, fake_prism):
    fake_prism({"reach": "1.0", "steps": "6.000000000001"})
    code = main(
        ["check", str(CORPUS / "chain3.pm"), str(_check_props(tmp_path)), "--engine", "both", "--const", "p=0.5"]
    )
    assert code == 0, capsys.readouterr().err
