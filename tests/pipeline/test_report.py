"""The certification report on small fixture sweeps (2 rounds, high robot, one task mix, three
strategies; not the paper sweep): what a browser shows (verdict banner on the first screen,
no sideways scrolling at 1280 px, every figure decoded, every internal link resolving, a PDF
of at least 3 pages), that a failing requirement turns the banner FAIL and its matrix cell
red, that the provenance lines follow the engine and the arithmetic of the run, and that
no Markdown table is wider than 12 columns while the CSVs keep every column."""

from __future__ import annotations

import html
import json
import re
from pathlib import Path

import pandas as pd
import pytest

from generator.model.params import DEFAULT_PARAMS
from generator.pipeline.markdown import MAX_COLUMNS, markdown_table, widest_table
from generator.pipeline.verify import verify
from generator.pipeline.records import Record, read_records

from report_browser import CHROMIUM, pdf_pages, probe

needs_browser = pytest.mark.skipif(CHROMIUM is None, reason="chromium not installed (apt-get install chromium)")

SWEEP = """
[sweep]
name = "{name}"
engine = "{engine}"
params = "{params}"
properties = [{props}]
{extra}
[grid]
robot = ["high"]
design_mix = [0.5]
x = [{xs}]
p = "design_mix"
[grid.params]
"game.rounds" = [{rounds}]
"""

REQ = """// RATIONALE: accuracy requirement of the test
// SCOPE: x=0,1,2 robot=high
"req_acc": R{{"c_rate"}}>={bound} [ F "end" ];

// RATIONALE: fatigue stays low (test)
// SCOPE: x=0,1,2 robot=high
// XFAIL (x=0,p=0.1): a documented expected failure at a point this sweep does not hold
"req_fat": R{{"fatigue"}}<=5 [ F "end" ];
"""

PROPS = '"efficiency.props", "accuracy.props", "fatigue.props", "trust.props"'


def _run(
    tmp: Path,
    *,
    bound: float = 0.9,
    name: str = "tiny",
    engine: str = "storm",
    extra: str = "",
    props: str = PROPS,
    xs: str = "0, 1, 2",
    rounds: int = 2,
    pdf: bool = False,
    belief: bool = False,
    figures: bool = True,
) -> tuple[int, Path]:
    sweep = tmp / f"{name}.toml"
    sweep.write_text(
        SWEEP.format(name=name, engine=engine, params=DEFAULT_PARAMS, props=props, extra=extra, xs=xs, rounds=rounds)
    )
    req = tmp / f"req_{name}.props"
    req.write_text(REQ.format(bound=bound))
    results = tmp / f"results_{name}"
    res = verify(
        results=results,
        jobs=1,
        sweep_file=sweep,
        requirements_file=req,
        goldens=False,
        belief=belief,
        progress=False,
        pdf=pdf,
        figures=figures,
    )
    return res.exit_code, results


@pytest.fixture(scope="module")
def passing(tmp_path_factory):
    return _run(tmp_path_factory.mktemp("report"), belief=True)


@pytest.fixture(scope="module")
def printed(tmp_path_factory):
    """The passing run with its PDF printed (the browser tests: slow tier)."""
    return _run(tmp_path_factory.mktemp("report_pdf"), pdf=True, belief=True)


@pytest.fixture(scope="module")
def failing(tmp_path_factory, passing):
    # a bound between the smallest and the largest accuracy of the three strategies (values
    # from the passing run's CSV) makes the strategies below it fail
    acc = _accuracy(passing[1])
    bound = round((min(acc.values()) + max(acc.values())) / 2, 6)
    code, results = _run(tmp_path_factory.mktemp("report_fail"), bound=bound, name="tight", figures=False)
    return code, results, bound, acc


def _accuracy(results: Path) -> dict[str, float]:
    metrics = pd.read_csv(results / "tables" / "metrics.csv")
    return dict(zip(metrics["strategy"], metrics["accuracy"]))


def _summary(results: Path) -> dict[str, str]:
    """The report.md summary lines (item -> statement)."""
    md = (results / "report" / "report.md").read_text()
    block = md.split("## Document control", 1)[0]
    return {m.group(1).strip(): m.group(2).strip() for m in re.finditer(r"^\| ([^|]+) \| (.*) \|$", block, re.M)}


def _provenance(results: Path) -> dict[str, str]:
    md = (results / "report" / "report.md").read_text()
    block = md.split("## Tool confidence", 1)[1].split("\n## ", 1)[0]
    return {m.group(1).strip(): m.group(2).strip() for m in re.finditer(r"^\| ([^|]+) \| (.*) \|$", block, re.M)}


# ---- in the browser -----------------------------------------------------------------------


@needs_browser
def test_the_report_reads_in_a_browser_at_1280_px(printed):
    code, results = printed
    assert code == 0
    page = results / "report" / "report.html"
    r = probe(page, width=1280, height=800)
    assert r["bannerText"] == "PASS" and "pass" in r["bannerClass"].split()
    assert r["bannerBottom"] <= 800, r  # the verdict is on the first screen
    assert r["innerWidth"] == 1280
    assert r["scrollWidth"] <= r["innerWidth"], r  # no sideways scrolling
    embedded = page.read_text().count('src="data:image/png;base64,')
    assert embedded >= 7  # Figs 6, 7, 8, 11-14
    assert len(r["images"]) == embedded
    assert all(w > 0 for _, w in r["images"]), r["images"]
    assert r["internal"] >= 20 and r["broken"] == [], r["broken"]
    for href in r["other"]:  # relative links point at files of the run
        assert (page.parent / href.split("#")[0]).exists(), href


@needs_browser
def test_a_pdf_of_at_least_three_pages_is_printed_beside_the_html(printed):
    pdf = printed[1] / "report" / "report.pdf"
    assert pdf.read_bytes()[:5] == b"%PDF-"
    assert pdf_pages(pdf) >= 3


@needs_browser
def test_a_failing_requirement_turns_the_banner_fail_and_its_cell_red(failing):
    code, results, bound, acc = failing
    assert code != 0
    r = probe(results / "report" / "report.html")
    assert r["bannerText"] == "FAIL" and "fail" in r["bannerClass"].split()
    assert r["bannerBottom"] <= 800
    order = ["no-trust", "single-round", "multi-round"]  # the matrix's row order
    acc_cells = r["cells"][:3]  # req_acc comes first
    for strategy, (cls, colour, text) in zip(order, acc_cells):
        rgb = tuple(int(v) for v in re.findall(r"\d+", colour)[:3])
        margin = acc[strategy] - bound
        assert text.split("g:")[0] == f"{margin:+.3g}"  # then "g:<game verdict>"
        if acc[strategy] < bound:
            assert "fail" in cls.split()
            assert rgb[0] >= 200 and rgb[1] <= 90 and rgb[2] <= 90, colour  # red
        else:
            assert "pass" in cls.split() and rgb[1] > rgb[0], colour  # green


# ---- without a browser --------------------------------------------------------------------


def test_the_failing_run_names_the_failure_in_banner_and_matrix(failing):
    _, results, bound, acc = failing
    page = (results / "report" / "report.html").read_text()
    assert '<section id="summary" class="banner fail"' in page
    below = sum(1 for v in acc.values() if v < bound)
    assert below >= 1
    assert len(re.findall(r'<td class="cell fail"', page)) == below
    assert f"{below} requirement verdicts FAIL" in page
    md = (results / "report" / "report.md").read_text()
    assert md.startswith("# ") and f"**FAIL**: {3 - below + 3} passed, {below} failed" in md


def test_provenance_follows_the_engine_and_the_arithmetic(tmp_path, passing):
    import stormpy

    _, floating = passing
    # one point of one round each: exact arithmetic is slow
    _, exact = _run(tmp_path, name="exact", extra="exact = true", xs="2", rounds=1, figures=False)
    _, sim = _run(tmp_path, name="sim", engine="sim", extra="paths = 300\nseed = 5", xs="2", rounds=1, figures=False)
    f, e, s = _provenance(floating), _provenance(exact), _provenance(sim)
    assert f"stormpy {stormpy.__version__}" in f["engines"]
    assert "sound" in f["arithmetic"] and "exact" not in f["arithmetic"]
    # the widest sound interval, read from the record files themselves
    widths = [
        r["upper"] - r["lower"]
        for f_ in (floating / "records" / "tiny").glob("*.json")
        for run in json.loads(f_.read_text())["runs"]
        for r in run["results"]
        if r["kind"] == "sound-bounds" and r["error"] is None and not isinstance(r["value"], bool)
    ]
    assert widths and (
        f"widest guaranteed interval {max(widths):.3g}" in f["precision"]
        if max(widths) > 0
        else f"coincide for all {len(widths)} values" in f["precision"]
    )
    assert e["arithmetic"].startswith("exact rational arithmetic")
    assert "sound" not in e["arithmetic"] and "exact (no rounding error)" in e["precision"]
    assert s["engines"].startswith("sim (hrc-sim") and "storm" not in s["engines"]
    assert s["arithmetic"].startswith("statistical estimates")
    assert "confidence interval" in s["precision"]
    for p in (f, e, s):
        assert p["PRISM"].startswith("not used")
        assert p["cross-check"].startswith("not run")
    assert _summary(exact)["arithmetic"] == e["arithmetic"]  # the banner says the same
    html_sim = (sim / "report" / "report.html").read_text()
    assert "300 paths, seed 5" in html.unescape(html_sim)


def test_markdown_tables_are_at_most_12_columns_and_csvs_keep_every_column(passing):
    _, results = passing
    mds = sorted((results / "tables").glob("*.md")) + [results / "report" / "report.md"]
    for md in mds:
        assert widest_table(md.read_text()) <= MAX_COLUMNS, md.name
    csv = pd.read_csv(results / "tables" / "metrics.csv")
    assert len(csv.columns) > MAX_COLUMNS  # the CSV was not cut
    text = (results / "tables" / "metrics.md").read_text()
    for col in csv.columns:
        if col not in ("x",):
            assert f" {col} " in text, col  # every column is somewhere in the MD


def test_markdown_split_repeats_the_keys_and_keeps_every_value():
    df = pd.DataFrame(
        {
            "robot": ["high", "low"],
            "strategy": ["a", "b"],
            **{f"v{i}": [i, i + 0.5] for i in range(25)},
            "engine": ["s", "s"],
        }
    )
    text = markdown_table(df)
    tables = [t for t in text.split("\n\n") if t.startswith("|")]
    assert all(widest_table(t) <= MAX_COLUMNS for t in tables)
    varying = [t for t in tables if "| robot" in t.splitlines()[0]]
    assert len(varying) == 3  # 25 values / (12 - 2 keys) columns
    for i in range(25):
        assert sum(f" v{i} " in t.splitlines()[0] for t in varying) == 1
    assert "| engine" in text and "value (same in every row)" in text
    assert markdown_table(df.iloc[:, :5]).count("\n") == 3  # narrow: one plain table


def test_the_report_id_is_a_hash_of_the_inputs(passing, failing):
    md_p = (passing[1] / "report" / "report.md").read_text()
    md_f = (failing[1] / "report" / "report.md").read_text()
    ids = [re.search(r"\| report id \| ([0-9a-f]{16}) \|", t).group(1) for t in (md_p, md_f)]
    assert ids[0] != ids[1]  # another requirement bound, another id
    from generator.pipeline.report import provenance as pv

    records = read_records(passing[1] / "records" / "tiny")
    assert pv.report_id(records, [("x", "1")]) == pv.report_id(list(reversed(records)), [("x", "1")])
    assert pv.report_id(records, [("x", "1")]) != pv.report_id(records, [("x", "2")])


def _rec(runs: list[dict], status: str = "ok", error: str | None = None, checks: tuple[str, ...] = ()) -> Record:
    return Record.from_json(
        {
            "sweep": "t",
            "point": {"robot": "high", "design_mix": 0.5, "x": 2, "strategy": "multi-round", "p": 0.5, "overrides": {}},
            "status": status,
            "error": error,
            "checksum": "c" * 64,
            "runs": runs,
            "model": {"path": "m.pm", "sha256": "0" * 64},
            "cross_check": [
                {
                    "property": name,
                    "constants": [["x", 2]],
                    "status": st,
                    "values": [["storm", "0.5"], ["prism", "0.5"]],
                    "reason": "",
                }
                for name, st in (c.split("=") for c in checks)
            ],
        }
    )


def _engine_run(engine: str, version: str, value: float, kind: str, lo: float, hi: float) -> dict:
    return {
        "engine": engine,
        "engine_version": version,
        "notes": [],
        "results": [
            {
                "name": "acc",
                "text": "",
                "value": value,
                "lower": lo,
                "upper": hi,
                "kind": kind,
                "error": None,
                "exact": None,
                "seconds": 0.1,
            },
            {
                "name": "req",
                "text": "",
                "value": True,
                "lower": None,
                "upper": None,
                "kind": "numeric",
                "error": None,
                "exact": None,
                "seconds": 0.1,
            },
        ],
    }


def test_prism_and_the_cross_check_are_read_from_the_records():
    from generator.pipeline.report.provenance import provenance

    storm = _engine_run("storm", "stormpy 9.9 (Storm 9.9)", 0.5, "sound-bounds", 0.4999, 0.5001)
    prism = _engine_run("prism", "PRISM 4.10", 0.5, "numeric", None, None)
    both = provenance(
        [
            _rec([storm, prism], checks=("acc=agree", "req=agree")),
            _rec([storm, prism], checks=("acc=agree", "req=unsupported")),
        ]
    )
    assert both.prism == "PRISM 4.10, 2 points"  # version as the record has it
    assert both.crosscheck.statement.startswith(
        "prism and storm agree on all 2 points: 3 values agree (|a - b| <= max(1e-06"
    )
    assert both.crosscheck.statement.endswith("1 unsupported by one engine")
    assert both.crosscheck.values_compared == 3
    # widest interval by hand: 0.5001 - 0.4999 = 2e-4, relative to 0.5001
    assert "widest guaranteed interval 0.0002 (relative 0.0004)" in both.precision
    assert "4 true/false answers" in both.arithmetic
    one = provenance([_rec([storm])])
    assert one.prism.startswith("not used") and one.crosscheck.statement.startswith("not run")
    bad = provenance(
        [
            _rec([storm]),
            _rec(
                [], status="error", error=("m.pm: engines disagree on acc at x=2: storm=0.5, prism=0.6; differ by 0.1")
            ),
        ]
    )
    assert bad.crosscheck.disagreements == 1 and "DISAGREE" in bad.crosscheck.statement


def test_a_run_on_both_engines_names_prism_and_the_cross_check(tmp_path):
    from generator.engines.prism import PrismEngine

    prism = PrismEngine()
    if not prism.available():
        pytest.skip(prism.unavailable_reason())
    code, results = _run(tmp_path, name="both", engine="both", xs="2", rounds=1)
    p = _provenance(results)
    assert p["PRISM"] == f"{prism.version()}, 1 point"  # asked of the PRISM binary itself
    assert "prism (" in p["engines"] and "storm (" in p["engines"]
    assert p["cross-check"].startswith("prism and storm agree on all 1 point:")
    assert _summary(results)["cross-check"] == p["cross-check"]


def test_the_assurance_case_has_a_claim_and_evidence_per_requirement(passing):
    page = (passing[1] / "report" / "report.html").read_text()
    svg = page.split('<figure class="gsn">', 1)[1].split("</figure>", 1)[0]
    titles = re.findall(r"<title>([^<]*)</title>", svg)
    goals = [t for t in titles if re.match(r"G\d+[ :]", t)]
    assert [t.split(":")[1].split()[0] for t in goals if not t.startswith("G0")] == [
        "req_acc",
        "req_fat",
    ]  # the fixture's two requirements
    assert sum(t.startswith("Sn") for t in titles) == 2
    # req_fat documents one expected failure, req_acc none: one justification node
    assert [t.split()[0] for t in titles if t.startswith("J")] == ["J2:"]
    assert 'href="#req-req_fat"' in svg and 'href="#req-req_acc-evidence"' in svg


def test_passes_closer_than_the_approximation_error_are_marked(passing):
    from generator.paths import ROOT
    from generator.pipeline.report.requirements_view import requirement_views
    from generator.pipeline.report.robustness import robustness
    from generator.pipeline.report.tables import ApproxRow
    from generator.pipeline.verdicts import evaluate
    from generator.props.requirements import read_requirements

    _, results = passing
    # end to end: req_acc's quantity R{"c_rate"} is the simulated metric "accuracy"; the
    # marked cells are the passes whose margin is below max |diff| of approximation.csv (the selected representation)
    belief = pd.read_csv(results / "tables" / "approximation.csv")
    err = belief.loc[belief["metric"] == "accuracy", "diff"].abs().max()
    acc = _accuracy(results)
    thin = sum(1 for v in acc.values() if 0 <= v - 0.9 < err)
    page = (results / "report" / "report.html").read_text()
    assert len(re.findall(r'<td class="cell pass thin"', page)) == thin
    md = (results / "report" / "report.md").read_text()
    assert f"simulated metric 'accuracy': measured |DTMC − exact| up to {err:.3g}" in md
    # with a (made-up) error of 1.0 every passing req_acc verdict is marked, req_fat (its
    # quantity R{"fatigue"} was not simulated) has no entry
    req = results.parent / "req_tiny.props"
    records = read_records(results / "records" / "tiny")
    reqs = read_requirements(req)
    views = requirement_views(reqs, evaluate(reqs, records), records, req, ROOT)
    rob = robustness(views, records, [ApproxRow("accuracy", 3, 1.0, 1.0, 0, "high")])
    assert set(rob) == {"req_acc"}
    assert len(rob["req_acc"].thin) == rob["req_acc"].passing == 3


def test_without_chromium_the_pdf_is_skipped_with_one_line(tmp_path, monkeypatch):
    from generator.pipeline.report.render import print_pdf

    html_file = tmp_path / "r.html"
    html_file.write_text("<html><body>x</body></html>")
    monkeypatch.setenv("HRC_CHROMIUM", str(tmp_path / "no-such-browser"))
    out = print_pdf(html_file, tmp_path / "r.pdf")
    assert out.path is None and not (tmp_path / "r.pdf").exists()
    assert out.message.startswith("PDF skipped: chromium not installed")
    assert "\n" not in out.message


def test_the_banner_fails_when_the_approximation_gate_fails(tmp_path):
    """`hrc verify` exits non-zero on the approximation gate (spells models outside their
    bound); the report's headline must say FAIL too, naming the gate, not PASS."""
    from types import SimpleNamespace

    from generator.model.params import load_params
    from generator.pipeline.report import ReportInputs, _banner

    prov = SimpleNamespace(engines=(), arithmetic="", crosscheck=SimpleNamespace(statement=""))
    base = dict(results=tmp_path, params=load_params(DEFAULT_PARAMS), records=(), verdicts=())
    clean = _banner(ReportInputs(**base), prov, "")
    assert clean.verdict == "PASS" and clean.reasons == ()
    finding = "high single-round p=0.5 trust_end: spells 5.6 vs game 5.75 (|diff| 0.15 > bound 0.05)"
    gated = _banner(ReportInputs(**base, approximation=(finding, finding)), prov, "")
    assert gated.verdict == "FAIL"
    assert any("approximation gate failed: 2 findings" in r for r in gated.reasons)
    one = _banner(ReportInputs(**base, approximation=(finding,)), prov, "")
    assert any("approximation gate failed: 1 finding (" in r for r in one.reasons)
