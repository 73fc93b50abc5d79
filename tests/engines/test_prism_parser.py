"""The PRISM output parsers on every recorded sample in shared/prism-output (PRISM 4.10.2-dev).

Expected values come from the analytic formulas in shared/prism-output/models/chain.pctl
(q = 1-p = 0.8): P[F end] = 1, R{r}[F end] = 5(1-0.8^N), R{r}[I=5] = 10*0.8^N (N<=5),
P[F end & x=2] = P[F "fail"] = 1-0.8^N, R{cost}[F end] = 10(1-0.8^N), P>0.4[F "fail"] iff
1-0.8^N > 0.4; chain2.pctl: P[F<=T fail] = 1-0.8^min(T,N); guess.pomdp: 0.8/0.2/8/8/3.
"""

from __future__ import annotations

import os
from fractions import Fraction
from pathlib import Path

import pytest

from generator.props.constants import parse_constant_spec
from generator.engines.base import CheckRun
from generator.engines.prism import (
    combine_prism_output,
    parse_prism_stdout,
    parse_prism_value,
    parse_results_comment,
    parse_results_csv,
    parse_results_dataframe,
    parse_results_matrix,
    parse_results_text,
)
from generator.props.files import read_properties

SHARED = Path(os.environ.get("HRC_SHARED") or Path(__file__).resolve().parents[3] / "shared")  # beside the clone
SAMPLES = SHARED / "prism-output"
MODELS = SAMPLES / "models"

pytestmark = pytest.mark.skipif(
    not SAMPLES.is_dir(), reason=f"{SAMPLES} not present: the PRISM samples live in shared/ beside the repository clone"
)

EXACT = 1e-12  # the CSV holds short decimals of exactly these values


def chain(n: int) -> list[object]:
    """chain.pctl's 7 properties at N=n, by the analytic formulas."""
    f = 1 - 0.8**n
    return [1.0, 5 * f, 10 * 0.8**n, f, 10 * f, f, f > 0.4]


def chain_exact(n: int) -> list[Fraction]:
    f = 1 - Fraction(4, 5) ** n
    return [Fraction(1), 5 * f, 10 * Fraction(4, 5) ** n, f, 10 * f, f]


def _read(name: str) -> str:
    return (SAMPLES / name).read_text(encoding="utf-8")


def _values(run: CheckRun) -> list[object]:
    out: list[object] = []
    for r in run.results:
        assert r.error is None, (r.name, r.error)
        out.append(r.value)
    return out


def _check_chain_runs(runs: list[CheckRun], ns: list[int]) -> None:
    assert [r.constants["N"] for r in runs] == ns
    for run, n in zip(runs, ns):
        got = _values(run)
        want = chain(n)
        assert got[:6] == pytest.approx(want[:6], rel=EXACT)
        assert got[6] is want[6]


def chain_props() -> list:
    return read_properties(path=MODELS / "chain.pctl")


# --- every sample ------------------------------------------------------------------------------

COVERED = {
    "01_dtmc_N3.stdout.txt",
    "02_sweep_csv.stdout.txt",
    "02_sweep.csv",
    "03_sweep_default.stdout.txt",
    "03_sweep.txt",
    "04_sweep_single_prop_csv.stdout.txt",
    "04_sweep_prop4.csv",
    "05_sweep2d_csv.stdout.txt",
    "05_sweep2d.csv",
    "06_sweep2d_matrix.stdout.txt",
    "06_sweep2d_matrix.csv",
    "07_sweep_dataframe.stdout.txt",
    "07_sweep_dataframe.csv",
    "08_sweep_comment.stdout.txt",
    "08_sweep_comment.txt",
    "09_pomdp.stdout.txt",
    "09_pomdp.csv",
    "10_pomdp_errors.stdout.txt",
    "10_pomdp_errors.csv",
    "11_sim_ci.stdout.txt",
    "12_sim_sprt.stdout.txt",
    "13_sim_apmc.stdout.txt",
    "14_exact.stdout.txt",
    "14_exact.csv",
    "15_walk2d_sparse.stdout.txt",
    "16_walk2d_explicit_tight.stdout.txt",
}


def test_every_sample_is_covered_here() -> None:
    files = {p.name for p in SAMPLES.iterdir() if p.is_file() and p.name != "INDEX.md"}
    assert files == COVERED, f"new or missing samples: {sorted(files ^ COVERED)}"


def test_every_stdout_parses_with_its_command_and_version() -> None:
    index = _read("INDEX.md")
    for name in sorted(n for n in COVERED if n.endswith(".stdout.txt")):
        out = parse_prism_stdout(_read(name))
        assert out.version == "4.10.2-dev", name
        assert out.command and out.command.startswith("prism "), name
        assert f"`{name}`" in index
        assert out.properties and out.blocks and not out.errors, name


def test_01_single_run() -> None:
    out = parse_prism_stdout(_read("01_dtmc_N3.stdout.txt"))
    assert out.model_type == "DTMC" and len(out.properties) == 7 and out.properties[3] == "P=? [ F end&x=2 ]"
    assert [b.index for b in out.blocks] == [1, 2, 3, 4, 5, 6, 7]
    assert [(m.states, m.initial, m.transitions) for m in out.models] == [(7, 1, 10)]
    [run] = combine_prism_output(properties=chain_props(), bindings=[{"N": 3}], stdout=out)
    assert run.states == 7 and run.transitions == 10 and run.model_type == "DTMC"
    _check_chain_runs([run], [3])
    assert all(r.kind == "numeric" and r.lower is None for r in run.results)  # PRISM gives no sound bounds


def test_02_sweep_csv_and_stdout_agree() -> None:
    stdout = parse_prism_stdout(_read("02_sweep_csv.stdout.txt"))
    tables = parse_results_csv(_read("02_sweep.csv"))
    assert len(tables) == 7 and tables[1].property == 'R{"r"}=? [ F end ]' and tables[1].columns == ("N", "Result")
    assert len(stdout.blocks) == 35 and stdout.warnings == ('Guard for command 1 of module "m" is never satisfied.',)
    bindings = parse_constant_spec("N=1:1:5")
    runs = combine_prism_output(properties=chain_props(), bindings=bindings, stdout=stdout, tables=tables)
    _check_chain_runs(runs, [1, 2, 3, 4, 5])
    assert [r.states for r in runs] == [3, 5, 7, 9, 11]
    # stdout alone gives the same values (PRISM prints them unrounded there)
    runs_stdout = combine_prism_output(properties=chain_props(), bindings=bindings, stdout=stdout)
    _check_chain_runs(runs_stdout, [1, 2, 3, 4, 5])


def test_03_default_text_export() -> None:
    tables = parse_results_text(_read("03_sweep.txt"))
    stdout = parse_prism_stdout(_read("03_sweep_default.stdout.txt"))
    runs = combine_prism_output(
        properties=chain_props(), bindings=parse_constant_spec("N=1:5"), stdout=stdout, tables=tables
    )
    _check_chain_runs(runs, [1, 2, 3, 4, 5])
    assert tables[4].property == 'R{"cost"}=? [ F end ]'


def test_04_single_property_export_has_no_property_line() -> None:
    [table] = parse_results_csv(_read("04_sweep_prop4.csv"))
    assert table.property is None and table.columns == ("N", "Result")
    stdout = parse_prism_stdout(_read("04_sweep_single_prop_csv.stdout.txt"))
    assert {b.index for b in stdout.blocks} == {4}
    prop4 = chain_props()[3]
    runs = combine_prism_output(
        properties=[prop4], indices=[4], bindings=parse_constant_spec("N=1:5"), stdout=stdout, tables=[table]
    )
    assert [r.results[0].value for r in runs] == pytest.approx([chain(n)[3] for n in range(1, 6)], rel=EXACT)


def _chain2_expect(n: int, t: int) -> float:
    return 1 - 0.8 ** min(t, n)


@pytest.mark.parametrize(
    "stdout_name, csv_name, parser",
    [
        ("05_sweep2d_csv.stdout.txt", "05_sweep2d.csv", parse_results_csv),
        ("06_sweep2d_matrix.stdout.txt", "06_sweep2d_matrix.csv", parse_results_matrix),
    ],
)
def test_05_06_two_constants_with_a_property_constant(stdout_name: str, csv_name: str, parser: object) -> None:
    props = read_properties(path=MODELS / "chain2.pctl")
    assert props[0].undefined_constants()[0].name == "T"
    [table] = parser(_read(csv_name))  # type: ignore[operator]
    assert table.columns == ("N", "T", "Result") and len(table.rows) == 6
    stdout = parse_prism_stdout(_read(stdout_name))
    assert [b.property_constants for b in stdout.blocks[:3]] == [(("T", "0"),), (("T", "2"),), (("T", "4"),)]
    bindings = parse_constant_spec("N=2:3,T=0:2:4")
    runs = combine_prism_output(properties=props, bindings=bindings, stdout=stdout, tables=[table])
    for run in runs:
        want = _chain2_expect(run.constants["N"], run.constants["T"])
        assert run.results[0].value == pytest.approx(want, abs=EXACT)
    assert [r.states for r in runs] == [5, 5, 5, 7, 7, 7]


def test_07_dataframe_export() -> None:
    tables = parse_results_dataframe(_read("07_sweep_dataframe.csv"))
    assert [t.property for t in tables] == [f"Property_{i}" for i in range(1, 8)]
    stdout = parse_prism_stdout(_read("07_sweep_dataframe.stdout.txt"))
    runs = combine_prism_output(
        properties=chain_props(), bindings=parse_constant_spec("N=1:2:5"), stdout=stdout, tables=tables
    )
    _check_chain_runs(runs, [1, 3, 5])


def test_08_comment_export_is_result_syntax() -> None:
    [table] = parse_results_comment(_read("08_sweep_comment.txt"))
    assert table.columns == ("N", "Result")
    assert [(n, float(v)) for n, v in table.rows] == [
        (n, pytest.approx(chain(int(n))[1], rel=EXACT)) for n in ("1", "3", "5")
    ]
    stdout = parse_prism_stdout(_read("08_sweep_comment.stdout.txt"))
    assert {b.index for b in stdout.blocks} == {2}


def test_09_pomdp_bounds() -> None:
    stdout = parse_prism_stdout(_read("09_pomdp.stdout.txt"))
    assert stdout.model_type == "POMDP"
    [info] = stdout.models
    assert (info.states, info.transitions, info.choices, info.observations) == (15, 26, 23, 8)
    props = read_properties(path=MODELS / "guess.props")
    [run] = combine_prism_output(
        properties=props, bindings=[{}], stdout=stdout, tables=parse_results_csv(_read("09_pomdp.csv"))
    )
    expected = [0.8, 0.2, 8.0, 8.0, 3.0]
    for r, e in zip(run.results, expected):
        assert (
            r.kind == "pomdp-bounds" and r.lower <= e + 1e-12 and r.upper >= e - 1e-12 and r.value == pytest.approx(e)
        )
    pmin = run.results[1]  # printed as [0.2,0.19999999999999996]: outer bound first
    assert (pmin.lower, pmin.upper) == (0.19999999999999996, 0.2)
    assert run.observations == 8


def test_10_pomdp_errors_map_to_their_properties() -> None:
    stdout = parse_prism_stdout(_read("10_pomdp_errors.stdout.txt"))
    tables = parse_results_csv(_read("10_pomdp_errors.csv"))
    assert tables[0].rows == (('Error: Cannot model check X "win" for POMDPs.',),)
    props = read_properties(path=MODELS / "pomdp_bad.props")
    [run] = combine_prism_output(properties=props, bindings=[{}], stdout=stdout, tables=tables)
    bad1, good, bad3 = run.results
    assert bad1.error == 'Cannot model check X "win" for POMDPs.' and bad1.value is None
    assert good.error is None and good.value == pytest.approx(0.8)
    assert bad3.error == "Target for reachability is not observable." and bad3.value is None


def test_11_simulation_confidence_intervals() -> None:
    stdout = parse_prism_stdout(_read("11_sim_ci.stdout.txt"))
    assert {b.mode for b in stdout.blocks} == {"simulate"} and not stdout.models
    [run] = combine_prism_output(properties=chain_props(), bindings=[{"N": 3}], stdout=stdout)
    want = chain(3)
    for r, w in zip(run.results[:6], want[:6]):
        assert r.kind == "estimate" and r.lower is not None and r.upper is not None
        assert r.lower <= w <= r.upper, (r.name, r.lower, w, r.upper)  # the true value is inside the 99 % CI
    r2 = run.results[1]
    assert r2.value == 2.4379 and r2.upper - r2.value == pytest.approx(0.020677477247590267, rel=1e-12)
    assert run.results[6].value is True and run.results[6].kind == "estimate"


def test_12_sprt_single_boolean() -> None:
    stdout = parse_prism_stdout(_read("12_sim_sprt.stdout.txt"))
    [block] = stdout.blocks
    assert block.index == 7 and block.result.value is True and block.result.confidence == 0.99


def test_13_apmc_errors_without_headers_go_to_the_right_properties() -> None:
    stdout = parse_prism_stdout(_read("13_sim_apmc.stdout.txt"))
    [run] = combine_prism_output(properties=chain_props(), bindings=[{"N": 3}], stdout=stdout)
    errors = [r.name for r in run.results if r.error]
    assert errors == ["prop2", "prop3", "prop5"]  # the reward properties
    assert all("APMC" in r.error for r in run.results if r.error)
    assert run.results[3].value == 0.4917 and run.results[3].lower == pytest.approx(0.4917 - 0.016276236307187292)


def test_14_exact_fractions() -> None:
    stdout = parse_prism_stdout(_read("14_exact.stdout.txt"))
    tables = parse_results_csv(_read("14_exact.csv"))
    runs = combine_prism_output(
        properties=chain_props(), bindings=parse_constant_spec("N=1:5"), stdout=stdout, tables=tables, exact=True
    )
    for run in runs:
        n = run.constants["N"]
        want = chain_exact(n)
        for i in (0, 1, 3, 4, 5):
            r = run.results[i]
            assert r.kind == "exact" and Fraction(r.exact) == want[i], (n, r.name, r.exact)
        assert "Exact engine does not yet handle the I operator" in run.results[2].error
        assert run.results[6].value is (float(want[3]) > 0.4)
    assert runs[4].results[1].exact == "2101/625"


def test_15_16_error_estimates_are_not_bounds() -> None:
    loose = parse_prism_stdout(_read("15_walk2d_sparse.stdout.txt")).blocks[0].result
    tight = parse_prism_stdout(_read("16_walk2d_explicit_tight.stdout.txt")).blocks[0].result
    assert loose.estimated and tight.estimated and tight.plus_minus < loose.plus_minus
    # The loose run's claimed error (1.1e-6) is 10x smaller than its real error (~1e-5):
    assert abs(loose.value - tight.value) > 5 * loose.plus_minus
    [run] = combine_prism_output(
        properties=read_properties(path=MODELS / "walk2d.pctl"),
        bindings=[{}],
        stdout=parse_prism_stdout(_read("15_walk2d_sparse.stdout.txt")),
    )
    assert run.states == 100485 and run.transitions == 398160
    assert all(r.kind == "numeric" and r.lower is None and "estimate" in (r.note or "") for r in run.results)


@pytest.mark.parametrize(
    "text, value, exact, pm, conf",
    [
        ("1.0 (exact floating point)", 1.0, None, None, None),
        ("1/5 (exact) (0.2)", 0.2, "1/5", None, None),
        ("1 (exact) (1.0)", 1.0, "1", None, None),
        ("false (exact)", False, None, None, None),
        ("true", True, None, None, None),
        (
            "0.11110078744326175 (+/- 1.0940754898713934E-6 estimated; rel err 9.847594378483849E-6)",
            0.11110078744326175,
            None,
            1.0940754898713934e-06,
            None,
        ),
        (
            "0.19999999999999998 (+/- -2.7755575615628914E-17; rel err -1.3877787807814457E-16)",
            0.19999999999999998,
            None,
            2.7755575615628914e-17,
            None,
        ),
        (
            "2.4379 (+/- 0.020677477247590267 with probability 0.99; rel err 0.008481675724020784)",
            2.4379,
            None,
            0.020677477247590267,
            0.99,
        ),
        ("true (with probability 0.99)", True, None, None, 0.99),
        ("9/5", 1.8, "9/5", None, None),
        ("Infinity", float("inf"), None, None, None),
    ],
)
def test_prism_value_forms(text: str, value: object, exact: str | None, pm: float | None, conf: float | None) -> None:
    v = parse_prism_value(text)
    assert v.value == value and type(v.value) is type(value)
    assert (v.exact, v.plus_minus, v.confidence) == (exact, pm, conf)


def test_prism_value_errors_and_junk() -> None:
    assert (
        parse_prism_value("Error: Target for reachability is not observable.").error
        == "Target for reachability is not observable."
    )
    with pytest.raises(ValueError):
        parse_prism_value("banana")
    with pytest.raises(ValueError, match="not a PRISM CSV"):
        parse_results_csv("a,b\n1,2\n")


def test_fatal_error_with_nonzero_exit_is_global() -> None:
    text = _read("01_dtmc_N3.stdout.txt").split("---------")[0] + '\nError: Undefined constant "N" must be defined.\n'
    out = parse_prism_stdout(text, exit_code=1)
    assert out.errors == ('Undefined constant "N" must be defined.',) and not out.blocks
    [run] = combine_prism_output(properties=chain_props(), bindings=[{}], stdout=out)
    assert all("no result" in r.error and "Undefined constant" in r.error for r in run.results)
