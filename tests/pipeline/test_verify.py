"""`hrc verify` end to end on a tiny sweep (2 rounds, one robot, one mix, three
strategies): exit codes for passing and failing requirements, the report shows a failure
with its value, the report's numbers are those of results/tables, and the HTML report is
self-contained. The report in a browser: tests/pipeline/test_report.py."""

from __future__ import annotations

import re
from pathlib import Path

import pandas as pd
import pytest

from generator.model.params import DEFAULT_PARAMS
from generator.pipeline.verify import verify

ROOT = Path(__file__).resolve().parents[2]

SWEEP = f"""
[sweep]
name = "tiny"
engine = "storm"
params = "{DEFAULT_PARAMS}"
properties = ["efficiency.props", "accuracy.props", "fatigue.props", "trust.props"]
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
"req_acc": R{{"c_rate"}}>={bound} [ F "end" ];
"""


def _run(tmp: Path, bound: float) -> tuple[int, Path, object]:
    sweep = tmp / "sweep.toml"
    sweep.write_text(SWEEP)
    req = tmp / f"req_{bound}.props"
    req.write_text(REQ.format(bound=bound))
    results = tmp / f"results_{bound}"
    res = verify(
        results=results,
        jobs=1,
        sweep_file=sweep,
        requirements_file=req,
        goldens=False,
        belief=False,
        progress=False,
        pdf=False,
    )
    return res.exit_code, results, res


@pytest.fixture(scope="module")
def passing(tmp_path_factory):
    return _run(tmp_path_factory.mktemp("verify"), 0.9)


def _verdicts(results: Path) -> pd.DataFrame:
    md = (results / "report" / "report.md").read_text()
    block = md.split("## Requirement verdicts", 1)[1].split("\n## ", 1)[0]
    rows = [l for l in block.splitlines() if l.startswith("|")]
    header = [c.strip() for c in rows[0].strip("|").split("|")]
    data = [[c.strip() for c in r.strip("|").split("|")] for r in rows[2:]]
    return pd.DataFrame(data, columns=header)


def test_requirements_that_hold_exit_zero(passing):
    code, results, _ = passing
    assert code == 0
    v = _verdicts(results)
    assert list(v["verdict"]) == ["PASS", "PASS", "PASS"]


def test_a_tightened_bound_fails_and_the_report_shows_the_value(tmp_path, passing):
    # accuracy of the three strategies at rounds=2 (values in the passing run's tables);
    # a bound between the smallest and the largest makes some points fail
    metrics = pd.read_csv(passing[1] / "tables" / "metrics.csv")
    acc = dict(zip(metrics["strategy"], metrics["accuracy"]))
    bound = round((min(acc.values()) + max(acc.values())) / 2, 6)
    code, results, _ = _run(tmp_path, bound)
    assert code != 0
    v = _verdicts(results)
    failing = v[v["verdict"] == "FAIL"]
    assert len(failing) >= 1
    for _, row in failing.iterrows():
        value = acc[row["strategy"]]
        assert value < bound
        assert float(row["value"]) == pytest.approx(value, rel=1e-5)
        assert float(row["margin"]) == pytest.approx(value - bound, rel=1e-4, abs=1e-9)


def test_report_numbers_equal_the_tables(passing):
    _, results, _ = passing
    metrics = pd.read_csv(results / "tables" / "metrics.csv")
    md = (results / "report" / "report.md").read_text()
    block = md.split("## Results per point", 1)[1].split("\n## ", 1)[0]
    rows = [l for l in block.splitlines() if l.startswith("|")]
    header = [c.strip() for c in rows[0].strip("|").split("|")]
    assert len(rows) - 2 == len(metrics)
    for line in rows[2:]:
        cells = dict(zip(header, (c.strip() for c in line.strip("|").split("|"))))
        row = metrics[(metrics["strategy"] == cells["strategy"]) & (metrics["robot"] == cells["robot"])]
        assert len(row) == 1
        for col in ("efficiency", "accuracy", "fatigue_end", "trust_end", "checks"):
            # the report prints 6 significant digits of the very same number
            assert float(cells[col]) == pytest.approx(float(row[col].iloc[0]), rel=5e-6), col


def test_report_is_self_contained(passing):
    _, results, _ = passing
    page = (results / "report" / "report.html").read_text()
    assert page.count("data:image/png;base64,") >= 7  # Figs 6, 7, 8, 11-14
    assert not re.search(r"(src|href)=[\"']https?://", page)  # nothing fetched from outside


CORPUS = ROOT / "tests" / "corpus"


def test_golden_run_counts_the_result_annotations(tmp_path):
    """golden_run is the library side of `hrc check --test`: at p=1/2 chain3.props has 13
    annotations with a value (derived by hand in chain3.pm) and one `RESULT: ?`."""
    from generator.pipeline.goldens import golden_run

    g = golden_run(CORPUS / "chain3.pm", CORPUS / "chain3.props", constants="p=0.5")
    assert (g.passed, g.failed, g.unsupported) == (13, 0, 1)
    # a wrong expected value (E0 = 6 at p=1/2, not 7) is one failure, named in its lines
    bad = tmp_path / "chain3_bad.props"
    bad.write_text(
        (CORPUS / "chain3.props")
        .read_text()
        .replace("// RESULT (p=0.5): 6\n// RESULT (p=0.2): 30", "// RESULT (p=0.5): 7\n// RESULT (p=0.2): 30")
    )
    g = golden_run(CORPUS / "chain3.pm", bad, constants="p=0.5")
    assert (g.passed, g.failed, g.unsupported) == (12, 1, 1)
    assert any("steps" in line and "expected 7" in line for line in g.lines)
    # a file that cannot be read is a failure with its reason, not an exception
    g = golden_run(CORPUS / "chain3.pm", CORPUS / "bad_syntax.props", constants="p=0.5")
    assert g.failed == 1 and g.lines


def test_run_goldens_checks_files_together_and_judges_each_alone(tmp_path):
    """The files' properties are checked in one build (same names in two files), and each
    file keeps its own counts: as golden_run of each file alone."""
    from generator.pipeline.goldens import golden_run, goldens_started, run_goldens

    again = tmp_path / "chain3_again.props"
    again.write_text((CORPUS / "chain3.props").read_text())
    bad = tmp_path / "chain3_bad.props"
    bad.write_text(
        (CORPUS / "chain3.props")
        .read_text()
        .replace("// RESULT (p=0.5): 6\n// RESULT (p=0.2): 30", "// RESULT (p=0.5): 7\n// RESULT (p=0.2): 30")
    )
    files = [CORPUS / "chain3.props", CORPUS / "bad_syntax.props", again, bad]
    joint = run_goldens([CORPUS / "chain3.pm"], files, constants="p=0.5")
    alone = [golden_run(CORPUS / "chain3.pm", f, constants="p=0.5") for f in files]
    # two models in two processes: each model's runs, in order
    two = run_goldens([CORPUS / "chain3.pm", CORPUS / "chain3.pm"], files, constants="p=0.5", jobs=2)
    assert two == joint + joint
    # started ahead (verify: beside PRISM's cross-check), collected later: the same runs
    with goldens_started([CORPUS / "chain3.pm"] * 2, files, jobs=2, constants="p=0.5") as wait:
        assert wait() == joint + joint
    assert [(g.props, g.passed, g.failed, g.unsupported) for g in joint] == [
        ("chain3.props", 13, 0, 1),
        ("bad_syntax.props", 0, 1, 0),
        ("chain3_again.props", 13, 0, 1),
        ("chain3_bad.props", 12, 1, 1),
    ]
    assert joint == alone


def test_the_phases_are_timed_in_the_order_they_ran(passing):
    from generator.cli.verify import phase_line

    res = passing[2]
    names = [p.name for p in res.phases]
    order = [
        "render check",
        "validate",
        "sweep",
        "tables",
        "goldens",
        "figures",
        "approximation",
        "game",
        "convergence",
        "report",
        "PDF",
    ]
    assert names == [n for n in order if n in names]  # in the order they ran
    # goldens, approximation and the PDF were not asked for in this run
    assert {"render check", "validate", "sweep", "tables", "figures", "report"} <= set(names)
    assert not {"goldens", "approximation", "PDF"} & set(names)
    assert all(p.seconds >= 0 and p.cpu_seconds >= 0 for p in res.phases)
    # laps: every second of the run is in some phase
    assert sum(p.seconds for p in res.phases) == pytest.approx(res.wall_seconds, abs=0.05)
    line = phase_line(res.phases, res.wall_seconds)
    assert line.startswith("time: render check ") and ", sweep " in line and line.endswith(" s")


def test_verify_checks_a_rotating_sample_of_batched_values_against_storm(passing):
    """verify's default reference: at every point about 1 in 4 of the batched values are
    checked again by Storm per property (floor or ceiling of a quarter of each point's
    batched properties), none differs, and the summary counts exactly those."""
    from generator.engines.batched.engine import NOTE, REFERENCE_NOTE

    _, _, res = passing
    summary = res.reference
    per_point = []
    for rec in res.records:
        batched = [r for r in rec.run.results if NOTE in (r.note or "")]
        compared = [r for r in batched if REFERENCE_NOTE in r.note]
        assert len(compared) in (len(batched) // 4, -(-len(batched) // 4)), rec.label
        per_point.append(len(compared))
    assert summary.compared == sum(per_point) and summary.points == sum(1 for n in per_point if n)
    assert summary.points == 3 and summary.differences == 0
    assert 0 < summary.covered <= summary.batched
    assert f"{summary.compared} values at 3 points" in summary.line()
