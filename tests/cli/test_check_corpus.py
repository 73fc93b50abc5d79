"""`hrc check --test` on every property file of tests/corpus (the issue's "Must show").

Each file's expected values are PRISM 4.10's (the command is recorded at the top of each
file) or hand-derived (in the model's comments). Every annotation must PASS or be
UNSUPPORTED with a reason, none may FAIL, and none may be left out of the summary line.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from generator.cli.main import main

CORPUS = Path(__file__).resolve().parents[1] / "corpus"
BAD = Path(__file__).resolve().parents[1] / "corpus_bad"
SUMMARY = re.compile(r"^(\d+) passed, (\d+) failed, (\d+) unsupported$")

# property file -> model (files named MODEL.props need no entry)
MODEL_OF = {
    "chain3.props": "chain3.pm",
    "chain3_decl.props": "chain3.pm",
    "chain3_formula.props": "chain3.pm",
    "bad_syntax.props": "chain3.pm",
    "unknown_label.props": "chain3.pm",
    "unknown_reward.props": "chain3.pm",
    "choice.props": "choice.nm",
    "doors.props": "doors.pomdp",
    "doors_unsupported.props": "doors.pomdp",
    "repair.props": "repair.sm",
    "repair_inst.props": "repair.sm",
    "die_lang.props": "die.pm",
    "queue.props": "queue.sm",
    "cell.props": "cell.sm",
}
# (passed, unsupported) per file, counted over all runs of its .args file
EXPECTED = {
    "chain3.props": (35, 4),
    "chain3_decl.props": (6, 0),
    "chain3_formula.props": (2, 0),
    "choice.props": (13, 0),
    "doors.props": (4, 0),
    "doors_unsupported.props": (0, 5),
    "repair.props": (6, 0),
    "repair_inst.props": (4, 0),
    "die_lang.props": (52, 0),
    "queue.props": (8, 0),
    "cell.props": (4, 0),
    "nokw.nm.props": (4, 0),
    "const_order.pm.props": (2, 0),
    "obs_after.pomdp.props": (1, 0),
    "runs.nm.props": (9, 0),
    "multi.nm.props": (5, 1),
    "bad_syntax.props": (0, 0),
    "unknown_label.props": (0, 0),
    "unknown_reward.props": (0, 0),
}


BROKEN = {"bad_syntax.props", "unknown_label.props", "unknown_reward.props"}


def _model(props: Path) -> Path:
    return CORPUS / MODEL_OF.get(props.name, props.name.removesuffix(".props"))


def _runs(props: Path) -> int:
    args = Path(str(props) + ".args")
    return (
        max(1, len({line.strip() for line in args.read_text().splitlines() if line.strip()})) if args.is_file() else 1
    )


@pytest.mark.parametrize("props", sorted(p.name for p in CORPUS.glob("*.props")))
def test_every_corpus_file_passes_or_is_unsupported(props: str, capsys: pytest.CaptureFixture[str]) -> None:
    path = CORPUS / props
    code = main(["check", str(_model(path)), str(path), "--test"])
    out = capsys.readouterr().out
    lines = out.strip().splitlines()
    m = SUMMARY.match(lines[-1])
    assert m, out[-2000:]
    passed, failed, unsupported = (int(x) for x in m.groups())
    # a broken file: its unexpected errors fail the run (exit 1), as under prism -test
    assert failed == 0 and code == (1 if props in BROKEN else 0), out[-3000:]
    assert not [ln for ln in lines if ln.startswith(("FAIL", "SKIP"))], out[-3000:]
    # every annotation is counted in every run it applies to (no SKIP lines above)
    assert (passed, unsupported) == EXPECTED[props], out[-3000:]
    for ln in lines:
        if ln.startswith("UNSUPPORTED"):
            assert " - " in ln and ln.split(" - ", 1)[1].strip(), ln  # always with a reason


def test_expected_table_covers_the_corpus() -> None:
    assert set(EXPECTED) == {p.name for p in CORPUS.glob("*.props")}


def test_strict_fails_on_unsupported(capsys: pytest.CaptureFixture[str]) -> None:
    args = ["check", str(CORPUS / "doors.pomdp"), str(CORPUS / "doors_unsupported.props"), "--test"]
    assert main(args) == 0
    assert main(args + ["--strict"]) == 1
    capsys.readouterr()


@pytest.mark.parametrize(
    "model, fragments",
    [
        ("sum11.pm", ["sum11.pm:10:3:", 'command 3 of module "die"', "sum to more than one (e.g. 1.1)"]),
        ("sum09.nm", ["sum09.nm:8:3:", 'command 2 of module "m"', "sum to less than one (e.g. 0.9)"]),
        ("cyclic.pm", ["cyclic.pm:4:", "cyclic dependency", "b -> a -> b"]),
        ("vardep.pm", ["vardep.pm:7:3:", 'command 1 of module "m"', "sum to less than one (e.g. 0.75)"]),
        (
            "unreachable_sum.pm",
            ["unreachable_sum.pm:8:3:", 'command 1 of module "m"', "sum to more than one (e.g. 1.4)"],
        ),
    ],
)
def test_models_prism_rejects_are_bad_input(
    model: str, fragments: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    """The messages PRISM 4.10 gives are recorded in each model's comment."""
    for extra in ([], ["--test"]):
        code = main(["check", str(BAD / model), str(BAD / "any.props"), *extra])
        captured = capsys.readouterr()
        assert code == 2 and captured.out == "", captured
        assert captured.err.count("\n") == 1 and captured.err.startswith("hrc check: error: ")
        for f in fragments:
            assert f in captured.err, (f, captured.err)
