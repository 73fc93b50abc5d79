"""`hrc check` (run_check), the property-file reader and the constant specs.

Golden values are derived by hand in tests/corpus/*; PRISM's own results for the shared
samples (shared/prism-output) are used as a second opinion for --export.
"""

from __future__ import annotations

import argparse
import json
import os
import re
from fractions import Fraction
from pathlib import Path

import pytest

from generator.cli.check import add_check_arguments, run_check
from generator.pipeline.check_output import results_csv
from generator.pipeline.outcomes import evaluate_annotation, summary_line
from generator.props.constants import format_binding, format_constant_value, parse_constant_spec, parse_value
from generator.engines.base import PropertyResult
from generator.engines.prism import PRISM_HINT, parse_results_csv
from generator.errors import HrcError, PropertyFileError
from generator.props.files import (
    expand_property_text,
    parse_result_value,
    read_property_file,
    read_properties,
    select_properties,
)

CORPUS = Path(__file__).resolve().parents[1] / "corpus"
SHARED = Path(os.environ.get("HRC_SHARED") or Path(__file__).resolve().parents[3] / "shared")  # beside the clone
SAMPLES = SHARED / "prism-output"
SUMMARY = re.compile(r"^\d+ passed, \d+ failed, \d+ unsupported$")


@pytest.fixture
def hrc(capsys: pytest.CaptureFixture[str]):
    """Run `hrc check ARGS` through argparse + run_check; returns (exit code, stdout, stderr)."""

    def run(*argv: str | Path) -> tuple[int, str, str]:
        parser = argparse.ArgumentParser(prog="hrc check")
        add_check_arguments(parser)
        rc = run_check(parser.parse_args([str(a) for a in argv]))
        out, err = capsys.readouterr()
        return rc, out, err

    return run


def c(name: str) -> Path:
    return CORPUS / name


# --- hrc check --test on the corpus ---------------------------------------------------------------------


@pytest.mark.parametrize(
    "model, props, consts, counts",
    [
        # (passed, failed, unsupported); "?" annotations count as unsupported
        ("chain3.pm", "chain3.props", "p=0.2:0.3:0.5", (23, 0, 2)),  # 13+1 at p=0.5, 10+1 at p=0.2
        ("chain3.pm", "chain3.props", "p=1", (6, 0, 1)),
        ("chain3.pm", "chain3_decl.props", "p=0.5,T=2:3", (6, 0, 0)),
        ("repair.sm", "repair.props", "lam=2:2:4", (6, 0, 0)),  # R[I=t] from the transient distribution
        ("choice.nm", "choice.props", "q=0.25:0.25:0.5", (13, 0, 0)),
        ("doors.pomdp", "doors.props", "", (4, 0, 0)),
        ("doors.pomdp", "doors_unsupported.props", "", (0, 0, 5)),
    ],
)
def test_corpus_results_pass(hrc, model: str, props: str, consts: str, counts: tuple[int, int, int]) -> None:
    args = [c(model), c(props), "--test"] + (["--const", consts] if consts else [])
    rc, out, err = hrc(*args)
    lines = out.strip().splitlines()
    assert SUMMARY.match(lines[-1]), lines[-1]
    assert lines[-1] == f"{counts[0]} passed, {counts[1]} failed, {counts[2]} unsupported", out
    assert rc == 0 and err == ""
    assert not [ln for ln in lines if ln.startswith("FAIL")]


def test_exact_test_mode_compares_fractions(hrc) -> None:
    rc, out, _ = hrc(c("chain3.pm"), c("chain3.props"), "--const", "p=1/3", "--exact", "--test")
    assert rc == 0
    assert re.search(
        r"^PASS \S+chain3\.props:11 steps \(p=1/3\) \[storm\]: got 12, expected 12 - exactly equal$", out, re.M
    )
    assert re.search(r"^unchecked +1/3 +\d+/\d+", out, re.M)


def test_failing_result_gives_fail_line_and_exit_1(hrc, tmp_path: Path) -> None:
    props = tmp_path / "wrong.props"
    props.write_text('// RESULT: 5.9999\nR{"steps"}=? [ F "goal" ]\n// RESULT: Error\nP=? [ F "goal" ]\n')
    rc, out, _ = hrc(c("chain3.pm"), props, "--const", "p=0.5", "--test")
    assert rc == 1
    assert re.search(r"^FAIL \S+wrong\.props:1 prop1 \(p=0\.5\) \[storm\]: got 6\.?0*, expected 5\.9999$", out, re.M), (
        out
    )
    assert re.search(r"^FAIL \S+wrong\.props:3 prop2 .*expected Error - expected an error$", out, re.M)
    assert out.strip().splitlines()[-1] == "0 passed, 2 failed, 0 unsupported"
    # a looser tolerance makes the first one pass (relative error 1.7e-5)
    rc, out, _ = hrc(c("chain3.pm"), props, "--const", "p=0.5", "--test", "--tol", "1e-4")
    assert out.strip().splitlines()[-1] == "1 passed, 1 failed, 0 unsupported"


def test_skipped_annotations_are_listed_not_counted(hrc) -> None:
    rc, out, _ = hrc(c("chain3.pm"), c("chain3.props"), "--const", "p=1", "--test")
    assert rc == 0
    assert re.search(
        r"^SKIP \S+chain3\.props:8 steps \(p=0\.5\): RESULT 6 - its constants are not in this run$", out, re.M
    )
    assert "RESULT annotation(s) skipped" in out


def test_property_error_without_test_exits_1_and_keeps_other_rows(hrc, tmp_path: Path) -> None:
    props = tmp_path / "mdp.props"
    props.write_text('Pmax=? [ F "goal" ]\nP=? [ F "goal" ]\n')  # the second one needs min/max on an MDP
    rc, out, err = hrc(c("choice.nm"), props, "--const", "q=0.5")
    assert rc == 1
    assert re.search(r"^prop1 +0\.5 +1 ", out, re.M)
    assert err.count("\n") == 1 and "prop2 (q=0.5) [storm]" in err and "min" in err


# --- output formats --------------------------------------------------------------------------------------


def test_json_output(hrc) -> None:
    rc, out, _ = hrc(c("choice.nm"), c("choice.props"), "--const", "q=0.5", "--json", "--test")
    doc = json.loads(out)
    assert rc == 0 and doc["summary"] == "7 passed, 0 failed, 0 unsupported"
    [run] = doc["runs"]["storm"]
    assert run["constants"] == {"q": "0.5"} and run["states"] == 3 and run["model_type"] == "MDP"
    rmax = next(r for r in run["results"] if r["name"] == "rmax")
    assert rmax["value"] == pytest.approx(2.0, rel=1e-9) and rmax["kind"] == "sound-bounds"


def test_table_shows_exact_fractions(hrc) -> None:
    rc, out, _ = hrc(c("choice.nm"), c("choice.props"), "--const", "q=0.5", "--exact", "--prop", "pmax2,rmax")
    assert rc == 0
    assert re.search(r"^rmax +0\.5 +2 ", out, re.M) and re.search(r"^pmax2 +0\.5 +19/20 ", out, re.M)
    assert "pmin" not in out


needs_samples = pytest.mark.skipif(
    not SAMPLES.is_dir(), reason=f"{SAMPLES} not present (CI keeps shared/ beside the clone)"
)


def _norm(text: str | None) -> str:
    return re.sub(r"\s+", "", text or "")


@needs_samples
def test_export_matches_prism_csv_layout_and_values(hrc, tmp_path: Path) -> None:
    out_csv = tmp_path / "results.csv"
    rc, _, _ = hrc(
        SAMPLES / "models" / "chain.pm", SAMPLES / "models" / "chain.pctl", "--const", "N=1:1:5", "--export", out_csv
    )
    assert rc == 0
    ours = parse_results_csv(out_csv.read_text())
    prism = parse_results_csv((SAMPLES / "02_sweep.csv").read_text())
    assert [_norm(t.property) for t in ours] == [_norm(t.property) for t in prism]
    assert out_csv.read_text().count("\n\n") == len(ours) - 1 and out_csv.read_text().endswith("\n")
    for a, b in zip(ours, prism):
        assert a.columns == b.columns == ("N", "Result")
        for ra, rb in zip(a.rows, b.rows):
            assert ra[0] == rb[0]
            if rb[1] in ("true", "false"):
                assert ra[1] == rb[1]
            else:
                assert float(ra[1]) == pytest.approx(float(rb[1]), rel=1e-8)  # Storm precision 1e-10, PRISM's rounding


@needs_samples
def test_exact_export_matches_prism_exact(hrc, tmp_path: Path) -> None:
    out_csv = tmp_path / "exact.csv"
    rc, _, _ = hrc(
        SAMPLES / "models" / "chain.pm",
        SAMPLES / "models" / "chain.pctl",
        "--const",
        "N=1:5",
        "--exact",
        "--export",
        out_csv,
    )
    assert rc == 0
    ours = parse_results_csv(out_csv.read_text())
    prism = parse_results_csv((SAMPLES / "14_exact.csv").read_text())
    for k, (a, b) in enumerate(zip(ours, prism)):
        for ra, rb in zip(a.rows, b.rows):
            if rb[1].startswith("Error"):  # PRISM's exact engine has no R[I=5]; Storm's does: 10*(4/5)^N
                assert k == 2 and Fraction(ra[1]) == 10 * Fraction(4, 5) ** int(ra[0])
            elif rb[1] in ("true", "false"):
                assert ra[1] == rb[1]
            else:
                assert Fraction(ra[1]) == Fraction(rb[1])


def test_export_single_property_has_no_property_line(tmp_path: Path) -> None:
    r = PropertyResult(
        name="prop1",
        text="P=? [ F x ]",
        value=0.25,
        exact="1/4",
        lower=0.25,
        upper=0.25,
        kind="exact",
        error=None,
        seconds=0.0,
    )
    from generator.engines.base import CheckRun

    run = CheckRun(
        engine="storm",
        engine_version="x",
        constants={"N": 2},
        states=1,
        transitions=1,
        choices=None,
        observations=None,
        build_seconds=0.0,
        results=(r,),
    )
    props = read_properties(path=_write(tmp_path, "one.props", "P=? [ F x ]\n"))
    assert results_csv(properties=props, runs=[run], exact=False) == "N,Result\n2,0.25\n"
    assert results_csv(properties=props, runs=[run], exact=True) == "N,Result\n2,1/4\n"


# --- bad input: one line on stderr, exit 2 ----------------------------------------------------------------


@pytest.mark.parametrize(
    "argv, fragments",
    [
        (["nope.pm", "chain3.props"], ["nope.pm: model file not found"]),
        (["chain3.pm", "nope.props", "--const", "p=0.5"], ["nope.props: property file not found"]),
        (["../corpus_bad/bad_syntax.pm", "chain3.props"], ["bad_syntax.pm:5:34:", 'expecting ":"']),
        (["chain3.pm", "../corpus_bad/empty.props", "--const", "p=0.5"], ["empty.props: no properties"]),
        (["chain3.pm", "chain3.props"], ["chain3.pm: undefined constant p (double)", "--const p=", "NAME=LO:STEP:HI"]),
        (
            ["chain3.pm", "chain3_decl.props", "--const", "p=0.5"],
            ["chain3_decl.props: undefined constant T (int)", "--const T="],
        ),
        (["chain3.pm", "chain3.props", "--const", "p=0.5:"], ["bad constant spec 'p=0.5:'", "NAME=LO:HI"]),
        (["chain3.pm", "chain3.props", "--const", "p=0.5,M=3"], ["unknown constant 'M'", "p (double)"]),
        (["doors.pomdp", "doors.props", "--const", "acc=0.9"], ["constant acc is already defined in", "doors.pomdp"]),
        (
            ["chain3.pm", "chain3_decl.props", "--const", "p=0.5,T=2,half=0.3"],
            ["constant half is already defined in", "chain3_decl.props:3"],
        ),
        (
            ["chain3.pm", "chain3.props", "--const", "p=0.5", "--prop", "nope"],
            ["no property named 'nope'", "reach, steps"],
        ),
    ],
)
def test_bad_input_is_one_line_and_exit_2(hrc, argv: list[str], fragments: list[str]) -> None:
    args = [c(a) if i < 2 else a for i, a in enumerate(argv)]
    rc, out, err = hrc(*args)
    assert rc == 2 and out == ""
    assert err.startswith("hrc check: error: ") and err.count("\n") == 1, err
    for f in fragments:
        assert f in err, (f, err)


def test_prism_engine_choice_without_prism_is_a_one_line_hint(hrc, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PATH", "/nonexistent")
    monkeypatch.delenv("PRISM", raising=False)
    for choice in ("prism", "both"):
        rc, out, err = hrc(c("chain3.pm"), c("chain3.props"), "--const", "p=0.5", "--engine", choice)
        assert rc == 2 and out == "" and err == f"hrc check: error: --engine {choice}: {PRISM_HINT}\n"


# --- evaluate_annotation rules ----------------------------------------------------------------------------


def _res(**kw: object) -> PropertyResult:
    base: dict[str, object] = dict(
        name="x", text="t", value=None, exact=None, lower=None, upper=None, kind="numeric", error=None, seconds=0.0
    )
    base.update(kw)
    return PropertyResult(**base)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "result, expected, status",
    [
        (_res(value=0.488000001), "0.488", "PASS"),
        (_res(value=0.4881), "0.488", "FAIL"),
        (_res(value=0.0), "0", "PASS"),
        (_res(value=1e-4), "0", "FAIL"),  # expected 0: absolute tolerance
        (_res(value=True), "true", "PASS"),
        (_res(value=False), "true", "FAIL"),
        (_res(value=1.0), "true", "FAIL"),
        (_res(value=float("inf")), "Infinity", "PASS"),
        (_res(value=3.0), "Infinity", "FAIL"),
        (_res(value=0.85, kind="pomdp-bounds", lower=0.85, upper=0.85), "0.85", "PASS"),
        (_res(kind="pomdp-bounds", lower=0.80, upper=0.87), "0.85", "UNSUPPORTED"),  # inconclusive
        (_res(kind="pomdp-bounds", lower=0.86, upper=0.87), "0.85", "FAIL"),
        (_res(kind="pomdp-bounds", lower=0.84, upper=0.86), "[0.8,0.9]", "PASS"),
        # wider than PRISM's interval: both are sound bounds of one value, so only disjoint ones are a FAIL
        # (3x3grid.prism: [2.25, 2.875] at resolution 2 against PRISM's [2.8496, 2.875])
        (_res(kind="pomdp-bounds", lower=0.84, upper=0.95), "[0.8,0.9]", "UNSUPPORTED"),
        (_res(kind="pomdp-bounds", lower=2.25, upper=2.875), "[2.8496094277343733,2.8750000000000004]", "UNSUPPORTED"),
        (_res(kind="pomdp-bounds", lower=0.91, upper=0.95), "[0.8,0.9]", "FAIL"),
        (_res(kind="pomdp-bounds", lower=0.6, upper=0.7), "[0.8,0.9]", "FAIL"),
        (_res(kind="pomdp-lower", lower=0.84), "[0.8,0.9]", "UNSUPPORTED"),
        (_res(kind="pomdp-lower", lower=0.84), "0.85", "UNSUPPORTED"),
        (_res(kind="pomdp-lower", lower=0.9), "0.85", "FAIL"),
        (_res(value=5.99999, kind="sound-bounds", lower=5.9999, upper=6.00001), "6", "PASS"),
        (_res(error="UNSUPPORTED: POMDP: thresholds"), "true", "UNSUPPORTED"),
        # an unexpected engine error fails the test; an engine's UNSUPPORTED does not
        (_res(error="InvalidPropertyException: boom"), "1", "FAIL"),
        (_res(error="UNSUPPORTED: Storm: not implemented"), "1", "UNSUPPORTED"),
        (_res(error="Target for reachability is not observable."), "Error:not observable", "PASS"),
        (_res(error="anything"), "Error", "PASS"),
        (_res(value=0.5), "Error", "FAIL"),
        (_res(value=0.5), "?", "UNSUPPORTED"),
        (_res(value=1 / 3, exact="1/3", kind="exact"), "1/3", "PASS"),
    ],
)
def test_evaluate_annotation(result: PropertyResult, expected: str, status: str) -> None:
    got, reason = evaluate_annotation(result, parse_result_value(expected), tol=1e-5, exact=result.kind == "exact")
    assert got == status, reason


def test_summary_line_format() -> None:
    assert summary_line([]) == "0 passed, 0 failed, 0 unsupported"


# --- property files ------------------------------------------------------------------------------------------


def _write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def test_reader_names_lines_results_and_comments() -> None:
    ps = read_properties(path=c("chain3.props"))
    names = [p.name for p in ps]
    assert names[:5] == ["reach", "steps", "moves", "within3", "prop5"] and names[-1] == "unchecked"
    steps = ps[1]
    assert steps.line == 12 and steps.text == 'R{"steps"}=? [ F "goal" ]' and steps.named
    assert [(a.constants, a.number) for a in steps.results] == [
        ((("p", "0.5"),), 6),
        ((("p", "0.2"),), 30),
        ((("p", "1"),), 2),
        ((("p", "1/3"),), 12),
    ]
    assert steps.comment == "Expected steps (1+p)/p^2."
    assert ps[0].comment.startswith("Values derived by hand")  # the block since the file start
    assert ps[4].results[0].boolean is True and not ps[4].named
    assert ps[-1].results[0].kind == "unknown"
    assert ps[12].results[0].kind == "interval" and (ps[12].results[0].lower, ps[12].results[0].upper) == (
        Fraction(59, 10),
        Fraction(61, 10),
    )


def test_result_values_all_forms() -> None:
    cases = {
        "0.25": ("number", Fraction(1, 4)),
        "3/7": ("number", Fraction(3, 7)),
        "-2": ("number", -2),
        "1e-3": ("number", Fraction(1, 1000)),
        "Infinity": ("infinity", float("inf")),
        "-Infinity": ("infinity", float("-inf")),
    }
    for text, (kind, number) in cases.items():
        a = parse_result_value(text)
        assert (a.kind, a.number) == (kind, number), text
    assert parse_result_value("false").boolean is False
    assert parse_result_value("?").kind == "unknown"
    assert (
        parse_result_value("Error").error == ""
        and parse_result_value("Error: not observable").error == "not observable"
    )
    iv = parse_result_value("[0.8, 17/20]")
    assert (iv.kind, iv.lower, iv.upper) == ("interval", Fraction(4, 5), Fraction(17, 20))
    for bad in ("[1", "Errorx", "1/0", "3+"):
        assert parse_result_value(bad).kind == "invalid", bad


def test_reader_result_constants_apply_to_bindings(tmp_path: Path) -> None:
    f = _write(tmp_path, "a.props", "// RESULT (N=2,p=0.5): 1\n// RESULT: 3\nP=? [ F x=1 ]\n")
    [p] = read_properties(path=f)
    specific, generic = p.results
    assert specific.applies_to({"N": 2, "p": Fraction(1, 2)}) and not specific.applies_to({"N": 3, "p": Fraction(1, 2)})
    assert not specific.applies_to({"N": 2}) and generic.applies_to({})


def test_reader_declarations_are_inlined_for_storm() -> None:
    pf = read_property_file(path=c("chain3_decl.props"))
    assert [(d.kind, d.name, d.value) for d in pf.declarations] == [
        ("const", "T", None),
        ("const", "half", "1/2"),
        ("label", "start", "s=0"),
    ]
    bounded, leave, third = pf.properties
    assert [d.name for d in bounded.undefined_constants()] == ["T"] and leave.undefined_constants() == []
    assert expand_property_text(bounded, constants={"T": 3}) == 'P=? [ F<=(3) "goal" ]'
    assert expand_property_text(leave) == "P=? [ X !(s=0) ]"
    assert expand_property_text(third) == "P>=(1/2) [ X !(s=0) ]"
    assert any("label" in n for n in pf.notes)


def test_reader_substitution_leaves_reward_names_and_strings_alone(tmp_path: Path) -> None:
    f = _write(
        tmp_path,
        "d.props",
        'const int steps = 4;\nlabel "steps" = s=1;\nR{"steps"}=? [ C<=steps ] + P=? [ F "steps" ]\n',
    )
    [p] = read_properties(path=f)
    assert expand_property_text(p) == 'R{"steps"}=? [ C<=(4) ] + P=? [ F (s=1) ]'


def test_reader_inlines_labels_in_state_filters(tmp_path: Path) -> None:
    """PRISM's herman.pctl: ``{"k_tokens"}{max}`` is a state filter (a label), ``R{"k"}`` a reward name."""
    f = _write(
        tmp_path, "h.props", 'label "k" = n=2;\nR{"k"}=? [ F "s" {"k"}{max} ] + R {"k"}=? [ F "s" { "k" }{min} ]\n'
    )
    [p] = read_properties(path=f)
    assert expand_property_text(p) == 'R{"k"}=? [ F "s" {(n=2)}{max} ] + R {"k"}=? [ F "s" { (n=2) }{min} ]'


def test_reader_several_properties_per_line_and_trailing_comments(tmp_path: Path) -> None:
    f = _write(tmp_path, "m.props", 'P=? [ F "goal" ]; "b": P=? [ F s=1 ] // why\n\n  R{"steps"}=? [ F "goal" ];\n')
    ps = read_properties(path=f)
    assert [(p.name, p.line, p.column) for p in ps] == [("prop1", 1, 1), ("b", 1, 24), ("prop3", 3, 3)]
    assert ps[1].text == "P=? [ F s=1 ]"


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("", "no properties"),
        ("// only a comment\n", "no properties"),
        ('"a": P=? [ F "goal" ]\n"a": P=? [ F s=1 ]\n', ":2: property name 'a' is already used on line 1"),
        ("const int = 3;\nP=? [ F s=1 ]\n", ":1: bad constant declaration"),
        ("formula f;\nP=? [ F f ]\n", ":1: bad formula declaration"),
    ],
)
def test_reader_errors_name_file_and_line(tmp_path: Path, text: str, fragment: str) -> None:
    f = _write(tmp_path, "bad.props", text)
    with pytest.raises(PropertyFileError) as info:
        read_properties(path=f)
    msg = str(info.value)
    assert msg.startswith(str(f)) and fragment in msg and "\n" not in msg, msg


def test_select_properties() -> None:
    ps = read_properties(path=c("chain3.props"))
    assert [p.name for p in select_properties(ps, ["moves", "1"])] == ["reach", "moves"]  # file order
    assert select_properties(ps, []) == ps
    with pytest.raises(PropertyFileError, match="no property named 'zzz'"):
        select_properties(ps, ["zzz"])


# --- constant specs --------------------------------------------------------------------------------------------


def test_constant_spec_product_in_prism_order() -> None:
    b = parse_constant_spec("N=3,p=0.1:0.2:0.9,T=0:4")
    assert len(b) == 1 * 5 * 5
    assert b[0] == {"N": 3, "p": Fraction(1, 10), "T": 0} and b[1] == {"N": 3, "p": Fraction(1, 10), "T": 1}
    assert b[5]["p"] == Fraction(3, 10) and b[-1] == {"N": 3, "p": Fraction(9, 10), "T": 4}
    # PRISM nests by declaration order, not by switch order: order= reproduces it
    assert [tuple(x.values()) for x in parse_constant_spec("T=0:1,N=1:2", order=["N", "T"])] == [
        (1, 0),
        (1, 1),
        (2, 0),
        (2, 1),
    ]


def test_constant_spec_exact_ranges() -> None:
    pts = [x["p"] for x in parse_constant_spec("p=0.1:0.1:0.9")]
    assert len(pts) == 9 and pts[-1] == Fraction(9, 10) and all(isinstance(v, Fraction) for v in pts)
    assert [x["N"] for x in parse_constant_spec("N=1:2:6")] == [1, 3, 5]  # like PRISM: stops below hi
    assert [x["p"] for x in parse_constant_spec("p=1/3:1/3:1")] == [Fraction(1, 3), Fraction(2, 3), 1]
    assert parse_constant_spec("b=true,x=-2") == [{"b": True, "x": -2}]
    assert parse_constant_spec("") == [{}] and parse_constant_spec(" , ") == [{}]


@pytest.mark.parametrize(
    "spec",
    ["N", "N=", "N=1:", "N=3:1", "N=1:0:3", "N=1:-1:3", "N=a", "N=1,N=2", "1N=3", "b=true:false", "N=1:2:3:4", "p=1/0"],
)
def test_constant_spec_errors(spec: str) -> None:
    with pytest.raises(HrcError) as info:
        parse_constant_spec(spec)
    assert repr(spec) in str(info.value) and "expected NAME=VALUE, NAME=LO:HI or NAME=LO:STEP:HI" in str(info.value)


def test_constant_formatting() -> None:
    assert [
        format_constant_value(v) for v in (Fraction(1, 10), Fraction(1, 3), 3, True, Fraction(1, 400), Fraction(-5, 2))
    ] == ["0.1", "1/3", "3", "true", "0.0025", "-2.5"]
    assert format_binding({"N": 3, "p": Fraction(1, 10)}) == "N=3,p=0.1"
    assert parse_value("4/2") == 2 and isinstance(parse_value("4/2"), int)


# --- --engine both against recorded PRISM output (a stand-in `prism` replays a sample) ----------------


def _replay_prism(tmp_path: Path, stdout_name: str, csv_text: str) -> Path:
    import sys
    import textwrap

    csv_file = tmp_path / "replay.csv"
    csv_file.write_text(csv_text)
    script = tmp_path / "prism"
    script.write_text(
        textwrap.dedent(f"""\
        #!{sys.executable}
        import shutil, sys
        args = sys.argv[1:]
        if args == ["-version"]:
            print("PRISM version 4.10.2-dev"); sys.exit(0)
        shutil.copy({str(csv_file)!r}, args[args.index("-exportresults") + 1].rsplit(":", 1)[0])
        sys.stdout.write(open({str(SAMPLES / stdout_name)!r}).read())
        """)
    )
    script.chmod(0o755)
    return script


@needs_samples
def test_both_engines_agree_with_recorded_prism(hrc, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    csv_text = (SAMPLES / "02_sweep.csv").read_text()
    monkeypatch.setenv("PRISM", str(_replay_prism(tmp_path, "02_sweep_csv.stdout.txt", csv_text)))
    model, pctl = SAMPLES / "models" / "chain.pm", SAMPLES / "models" / "chain.pctl"
    rc, out, err = hrc(model, pctl, "--const", "N=1:1:5", "--engine", "both")
    assert rc == 0 and err == "", err
    assert "prism: PRISM 4.10.2-dev; DTMC with 3 states, 4 transitions (first of 5 constant settings)" in out
    assert re.search(r"^prop2 +3 +2\.44 +2\.44$", out, re.M)
    # a PRISM value off by 0.4 % is caught and named
    tampered = csv_text.replace("\n3,2.44\n", "\n3,2.45\n")
    assert tampered != csv_text
    monkeypatch.setenv("PRISM", str(_replay_prism(tmp_path, "02_sweep_csv.stdout.txt", tampered)))
    rc, out, err = hrc(model, pctl, "--const", "N=1:1:5", "--engine", "both")
    assert rc == 1
    assert err.startswith("hrc check: error: ") and "engines disagree on prop2 at N=3: storm=2.44, prism=2.45" in err


# --- the project's own property library against the committed models -------------------

_ROOT = Path(__file__).resolve().parents[2]


# the property library (HRC_PROPERTIES may point at a copy with a user's files: any file
# with RESULT lines is a golden, whatever its shape)
from generator.paths import PROPERTIES as _PROPERTIES  # noqa: E402

_GOLDEN_FILES = sorted(p.name for p in _PROPERTIES.glob("*.props") if "// RESULT" in p.read_text())


def test_property_files_with_goldens_exist():
    assert {"accuracy.props", "efficiency.props"} <= set(_GOLDEN_FILES)


@pytest.fixture(scope="session")
def library_goldens():
    """The goldens of every file with RESULT lines on the committed 100-round high-robot
    model (697k states), as `make verify` checks them: one build per binding (x=0, p in
    {0, 1}) for all the files together, each file judged on its own."""
    from generator.pipeline.goldens import run_goldens

    runs = run_goldens([_ROOT / "models" / "hrc_high_p0.5.pm"], [_PROPERTIES / f for f in _GOLDEN_FILES])
    return {g.props: g for g in runs}


@pytest.mark.parametrize("props", _GOLDEN_FILES)
def test_check_test_passes_on_every_property_file(props, library_goldens):
    """`hrc check MODEL PROPS --test` (its library side, golden_run) on each file of
    properties/ with RESULT lines, against a committed model, at the constants those lines
    name (x=0, p in {0, 1}: hand-derivable values); an engine error on a property without
    RESULT line fails the file too. Files without RESULT lines are parsed against every
    model in test_models."""
    g = library_goldens[props]
    assert g.failed == 0 and g.passed >= 1, g.lines


def test_parametric_closed_form(tmp_path, capsys):
    """Two independent steps that each succeed with p: P(win) = p^2 (by hand); --parametric
    leaves p open and prints the rational function."""
    from generator.cli.main import main

    model = tmp_path / "two.pm"
    model.write_text(
        "dtmc\nconst double p;\nmodule m\n  s : [0..3] init 0;\n"
        "  [] s=0 -> p : (s'=1) + (1-p) : (s'=3);\n"
        "  [] s=1 -> p : (s'=2) + (1-p) : (s'=3);\n  [] s>=2 -> true;\nendmodule\n"
    )
    props = tmp_path / "two.props"
    props.write_text('"win": P=? [ F s=2 ];\n')
    code = main(["check", str(model), str(props), "--parametric", "p", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0
    res = out["runs"]["storm"][0]["results"][0]
    assert res["kind"] == "parametric"
    # evaluate the printed function at a few p (only + - * / ^ and p appear)
    expr = res["exact"].replace("^", "**")
    for p in (0.1, 0.5, 0.9):
        assert eval(expr, {"__builtins__": {}}, {"p": p}) == pytest.approx(p * p, abs=1e-12)


# --- one property never stops the others ---------------------------------------------------------------


def test_problem_properties_are_their_own_errors(hrc, tmp_path: Path) -> None:
    """A property Storm cannot parse, an unknown label and an unknown reward structure each
    error on their own line; the other properties are still checked (exit 1 without --test)."""
    props = _write(
        tmp_path,
        "mixed.props",
        '// RESULT: 1\nP=? [ F "goal" ]\nP=? [ F "goal" & ]\nP=? [ F "nolabel" ]\n'
        'R{"nope"}=? [ F "goal" ]\n// RESULT: 6\nR{"steps"}=? [ F "goal" ]\n',
    )
    rc, out, err = hrc(c("chain3.pm"), props, "--const", "p=0.5")
    assert rc == 1 and re.search(r"^prop5 +0\.5 +6 ", out, re.M), out
    lines = err.strip().splitlines()
    assert len(lines) == 3 and all(line.startswith("hrc check: error: ") for line in lines)
    assert "prop2" in lines[0] and "column 18" in lines[0]
    # PRISM's words and place (line 4, column 9 of mixed.props, by hand)
    assert 'Undeclared label (""nolabel"", line 4, column 9)' in lines[1]
    assert 'unknown reward structure "nope"' in lines[2]
    # with --test the annotated ones pass, and the unexpected errors still fail the run
    rc, out, err = hrc(c("chain3.pm"), props, "--const", "p=0.5", "--test")
    assert rc == 1 and out.strip().splitlines()[-1] == "2 passed, 0 failed, 0 unsupported"


def test_engine_errors_are_unsupported_and_bad_results_fail(hrc, tmp_path: Path) -> None:
    props = _write(
        tmp_path,
        "u.props",
        '// RESULT: 0.5\n1 + multi(Pmax=? [ F "goal" ], Pmax=? [ F s=1 ])\n// RESULT: banana\nP=? [ F s=2 ]\n',
    )
    rc, out, _ = hrc(c("chain3.pm"), props, "--const", "p=0.5", "--test")
    assert rc == 1 and re.search(r"^UNSUPPORTED \S+u\.props:1 prop1 .* - unsupported, because ", out, re.M), out
    assert re.search(
        r"^FAIL \S+u\.props:3 prop2 .*invalid RESULT specification 'banana': unknown constant", out, re.M
    ), out


def test_multi_line_properties_and_model_formulas(hrc, tmp_path: Path) -> None:
    model = _write(
        tmp_path,
        "f.pm",
        "dtmc\nformula fin = s=2;\nmodule m\n  s : [0..2] init 0;\n"
        "  [] s<2 -> 0.5 : (s'=s+1) + 0.5 : (s'=0);\n  [] s=2 -> true;\nendmodule\n",
    )
    props = _write(
        tmp_path,
        "f.props",
        "// RESULT: 6 (hand: E0 = 2 + E0/2 + E1/2... = 6)\nR=? [ F fin ]\n// RESULT: 2\nfilter(count,\n   !fin)\n",
    )
    rc, out, _ = hrc(model, props, "--test")
    # no reward structure: an unexpected error, so the test fails
    assert out.strip().splitlines()[-1] == "1 passed, 1 failed, 0 unsupported", out
    assert rc == 1 and re.search(r"^PASS \S+f\.props:3 prop2 .*got 2, expected 2", out, re.M), out


def test_model_args_combine_with_props_args() -> None:
    """prism-auto runs every MODEL.args line with every PROPS.args line; -pathviaautomata is a flag."""
    from generator.props.args_files import combine, parse_args_line

    model = [parse_args_line("-const K=2", source="m.args:1"), parse_args_line("-const K=3 -exact", source="m.args:2")]
    props = [
        parse_args_line("-pathviaautomata -const T=1", source="p.args:1"),
        parse_args_line("-prop 2", source="p.args:2"),
    ]
    runs = combine(model, props)
    assert [(r.const, r.exact, r.props) for r in runs] == [
        ("K=2,T=1", False, ()),
        ("K=2", False, ("2",)),
        ("K=3,T=1", True, ()),
        ("K=3", True, ("2",)),
    ]
    assert runs[0].ignored == ("-pathviaautomata",) and runs[0].source == "m.args:1 + p.args:1"
    assert combine([], props) == props and combine(model, []) == model


def test_pareto_results_compare_as_prisms_harness() -> None:
    """ResultTesting.checkParetoAgainstExpectedResultString: same number of points, and each
    point of either list within 1e-5 (every coordinate) of one of the other, in any order."""
    annot = parse_result_value("[(0,1),(0.6,0.4)]")
    assert annot.kind == "pareto" and annot.points == ((0.0, 1.0), (0.6, 0.4))
    assert parse_result_value("[(0,1),(x,0.4)]").kind == "invalid"
    assert parse_result_value("[0.2,0.3]").kind == "interval"

    def res(*pts: tuple[float, float]) -> PropertyResult:
        return _res(kind="pareto", value=None, points=pts)

    assert evaluate_annotation(res((0.6, 0.39999999999999997), (0.0, 1.0)), annot, tol=1e-5)[0] == "PASS"
    assert evaluate_annotation(res((0.6, 0.400011), (0.0, 1.0)), annot, tol=1e-5)[0] == "FAIL"
    assert evaluate_annotation(res((0.0, 1.0)), annot, tol=1e-5)[0] == "FAIL"
    assert evaluate_annotation(res((0.0, 1.0), (0.0, 1.0000001)), annot, tol=1e-5)[0] == "FAIL"  # a point unmatched
    assert evaluate_annotation(_res(value=0.6), annot, tol=1e-5)[0] == "FAIL"


def test_cosafe_reward_is_prisms_value(hrc, tmp_path: Path) -> None:
    """R=? [ (F "goal") & (F s=1) ] on chain3.pm, p=0.5: PRISM 4.10 gives 5.999990463256836; a
    bounded operator inside is PRISM's error ('Time-bounded operators not supported in LTL')."""
    props = _write(
        tmp_path,
        "c.props",
        '// RESULT: 5.999990463256836\nR{"steps"}=? [ (F "goal") & (F s=1) ]\n'
        '// RESULT: Error:not supported\nR{"steps"}=? [ (F<=3 "goal") & (F s=1) ]\n',
    )
    rc, out, _ = hrc(c("chain3.pm"), props, "--const", "p=0.5", "--test")
    assert rc == 0 and out.strip().splitlines()[-1] == "2 passed, 0 failed, 0 unsupported", out


def test_pareto_front_drops_dominated_vertices() -> None:
    """Storm's under-approximation for PRISM's multiobj_dominated_point test has the dominated
    vertex (12.999, 4.0) beside (5, 4) (both objectives minimised)."""
    from generator.engines.storm.multi import pareto_front

    assert pareto_front([(12.999137399876775, 3.9999999999927924), (5.0, 3.999999999999999)], [False, False]) == (
        (5.0, 3.999999999999999),
    )
    assert pareto_front([(0.6, 0.4), (0.0, 1.0), (0.0, 0.0)], [True, True]) == ((0.0, 1.0), (0.6, 0.4))
