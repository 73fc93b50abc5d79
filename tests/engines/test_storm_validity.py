"""Models PRISM rejects are rejected by the Storm engine too (so a sweep point fails with the
message); PRISM 4.10's own messages are in the comments of tests/corpus_bad/*."""

from __future__ import annotations

from pathlib import Path

import pytest

from generator.engines.storm import StormEngine
from generator.engines.storm.validity import InvalidModel, command_positions
from generator.props.files import NamedProperty

BAD = Path(__file__).resolve().parents[1] / "corpus_bad"
MODELS = Path(__file__).resolve().parents[2] / "models"
PROP = [NamedProperty(name="p", text="P=? [ F true ]", line=1)]


def test_sum_above_one_names_module_command_and_line() -> None:
    with pytest.raises(
        InvalidModel,
        match=r'sum11\.pm:10:3: Probabilities in command 3 of module "die" sum to more '
        r"than one \(e\.g\. 1\.1\)",
    ):
        StormEngine().check(model=BAD / "sum11.pm", properties=PROP, constants={})


def test_constant_and_variable_dependent_sums() -> None:
    with pytest.raises(
        InvalidModel, match=r'sum09\.nm:8:3: .*command 2 of module "m" sum to less than one \(e\.g\. 0\.9\)'
    ):
        StormEngine().check(model=BAD / "sum09.nm", properties=PROP, constants={})
    with pytest.raises(InvalidModel, match=r"vardep\.pm:7:3: .*\(e\.g\. 0\.75\)"):
        StormEngine().check(model=BAD / "vardep.pm", properties=PROP, constants={})


def test_command_positions_skip_comments_and_strings() -> None:
    text = "dtmc\nmodule m // [x] not a command\n  s : [0..1] init 0;\n  [a] s=0 -> (s'=1);\n  [] s=1 -> true;\nendmodule\n"
    assert command_positions(text) == {"m": [(4, 3), (5, 3)]}


def test_the_project_models_are_valid() -> None:
    run = StormEngine().check(model=MODELS / "hrc_high_p0.5.pm", properties=PROP, constants={"x": 0, "p": 0.5})
    assert run.results[0].error is None and run.results[0].value == pytest.approx(1.0)


def _nested(depth: int, default: str) -> str:
    """(x=depth ? depth/1000 : (... (x=1 ? 1/1000 : default))) -- distinct leaves, so no
    simplification flattens it; the shape the spells curve tables render."""
    text = default
    for k in range(1, depth + 1):
        text = f"(x={k} ? {k}/1000 : {text})"
    return text


def test_deeply_nested_expressions_are_checked_not_crashed(tmp_path: Path) -> None:
    # x is assigned (else Storm folds it into a constant and the nesting away). 300 levels: far past the ~70 that made the validity check's parser exceed Python's
    # default recursion limit on the spells models (RecursionError instead of a result).
    model = tmp_path / "deep.pm"
    model.write_text(
        "dtmc\nformula pr = " + _nested(300, "1/2") + ";\n"
        "module m\n  x : [0..400] init 0;\n  y : [0..1] init 0;\n"
        "  [] y=0 -> pr : (y'=1) + (1-pr) : (y'=0);\n"
        "  [] y=1 & x<400 -> (x'=x+1);\n  [] y=1 & x=400 -> true;\nendmodule\n"
    )
    prop = [NamedProperty(name="two", text="P=? [ F<=2 y=1 ]", line=1)]
    run = StormEngine().check(model=model, properties=prop, constants={})
    assert run.results[0].error is None
    assert run.results[0].value == pytest.approx(0.75, abs=1e-12)  # 1 - (1/2)^2 by hand


def test_deeply_nested_sums_above_one_are_still_rejected(tmp_path: Path) -> None:
    model = tmp_path / "deep_bad.pm"
    model.write_text(
        "dtmc\nformula pr = " + _nested(300, "1/2") + ";\n"
        "module m\n  x : [0..400] init 0;\n  y : [0..1] init 0;\n"
        "  [] y=0 -> pr : (y'=1) + (11/10 - pr) : (y'=0);\n"
        "  [] y=1 & x<400 -> (x'=x+1);\n  [] y=1 & x=400 -> true;\nendmodule\n"
    )
    with pytest.raises(InvalidModel, match=r"deep_bad\.pm:6:3: .*sum to more than one"):
        StormEngine().check(model=model, properties=PROP, constants={})
