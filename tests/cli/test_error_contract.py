"""One error contract for both engines: a model PRISM rejects exits 2 with PRISM's words
whatever the engine; an unknown label reads as PRISM says it; ``--test`` fails on an
unexpected error; ``hrc ask`` takes ``--engine``. The wordings below were taken from PRISM
4.10 run on these very files (``prism M.pm P.props``); with $PRISM set, the tests run PRISM
again and compare."""

from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

import pytest

from generator.cli.main import main
from generator.engines.prism import PrismEngine

needs_prism = pytest.mark.skipif(not PrismEngine().available(), reason="PRISM not installed (set PRISM=)")

BODY = """dtmc

module m
  s : [0..2] init 0;
  {cmd0}
  {cmd1}
endmodule

label "done" = s>0;
"""
GOOD0, GOOD1 = "[] s=0 -> 0.5:(s'=1) + 0.5:(s'=2);", "[] s>0 -> (s'=s);"
# model -> (commands, PRISM 4.10's message)
MODELS = {
    "update": (GOOD0, "[] s>0 -> (s'=q);", 'Undeclared identifier ("q", line 6, column 17)'),
    "guard": ("[] s=0 & z>1 -> 0.5:(s'=1) + 0.5:(s'=2);", GOOD1, 'Undeclared identifier ("z", line 5, column 12)'),
    "prob": ("[] s=0 -> pp:(s'=1) + 1-pp:(s'=2);", GOOD1, 'Undeclared identifier ("pp", line 5, column 13)'),
}
SUM = ("[] s=0 -> 0.5:(s'=1) + 0.4:(s'=2);", GOOD1)
# PRISM's default engine and its explicit engine (which hrc's PRISM engine runs) word it so
SUM_DEFAULT = 'Probabilities in command 1 of module "m" sum to less than one (e.g. 0.9) for some states'
SUM_EXPLICIT = "Probabilities sum to 0.9 in state (s=0) (line 5, column 13)"
LABEL_PROPS = 'const int k = 1;\n"ok": P=? [ F "done" ];\n// RESULT: true\n"bad": P>=0.5 [ F<=k "dnoe" ];\n'
LABEL = 'Undeclared label (""dnoe"", line 4, column 22)'


def _model(tmp_path: Path, name: str, cmd0: str, cmd1: str) -> Path:
    path = tmp_path / f"{name}.pm"
    path.write_text(BODY.format(cmd0=cmd0, cmd1=cmd1))
    return path


def _props(tmp_path: Path, text: str = 'P=? [ F "done" ]\n') -> Path:
    path = tmp_path / "q.props"
    path.write_text(text)
    return path


def _prism_errors(*args: str) -> list[str]:
    out = subprocess.run([os.environ.get("PRISM", "prism"), *args], capture_output=True, text=True, timeout=300).stdout
    return [ln.removeprefix("Error: ").rstrip(".") for ln in out.splitlines() if ln.startswith("Error:")]


def _hrc(capsys, *args: str) -> tuple[int, str, str]:
    code = main(["check", *args])
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize("name", sorted(MODELS))
def test_undeclared_identifier_in_prisms_words_with_storm(tmp_path, capsys, name):
    cmd0, cmd1, words = MODELS[name]
    model = _model(tmp_path, name, cmd0, cmd1)
    code, _, err = _hrc(capsys, str(model), str(_props(tmp_path)))
    assert code == 2
    assert err.strip() == f"hrc check: error: {model}: {words}"
    assert "Storm parse error" not in err and "expecting" not in err


@needs_prism
def test_prism_says_what_the_tests_expect(tmp_path):
    props = _props(tmp_path)
    for name, (cmd0, cmd1, words) in MODELS.items():
        assert _prism_errors(str(_model(tmp_path, name, cmd0, cmd1)), str(props)) == [words]
    summed = str(_model(tmp_path, "sum", *SUM))
    (default,) = _prism_errors(summed, str(props))
    assert default.startswith(SUM_DEFAULT)
    assert _prism_errors(summed, str(props), "-explicit") == [SUM_EXPLICIT]
    ok = str(_model(tmp_path, "ok", GOOD0, GOOD1))
    assert _prism_errors(ok, str(_props(tmp_path, LABEL_PROPS))) == [LABEL]


@needs_prism
@pytest.mark.parametrize("engine", ["prism", "both"])
def test_invalid_model_exits_2_in_prisms_words_with_any_engine(tmp_path, capsys, engine):
    cmd0, cmd1, words = MODELS["update"]
    model = _model(tmp_path, "update", cmd0, cmd1)
    code, _, err = _hrc(capsys, str(model), str(_props(tmp_path)), "--engine", engine)
    assert code == 2 and err.strip() == f"hrc check: error: {model}: {words}"
    summed = _model(tmp_path, "sum", *SUM)
    code, _, err = _hrc(capsys, str(summed), str(_props(tmp_path)), "--engine", engine)
    assert code == 2 and err.count("hrc check: error:") == 1
    # both: Storm (first) answers in the words of PRISM's default engine
    assert (SUM_EXPLICIT if engine == "prism" else SUM_DEFAULT) in err


def test_probability_sum_with_storm_in_prisms_words(tmp_path, capsys):
    summed = _model(tmp_path, "sum", *SUM)
    code, _, err = _hrc(capsys, str(summed), str(_props(tmp_path)))
    assert code == 2 and SUM_DEFAULT in err and "sum.pm:5:3" in err


@pytest.mark.parametrize("engine", ["storm", pytest.param("prism", marks=needs_prism)])
def test_unknown_label_in_prisms_words_and_a_test_failure(tmp_path, capsys, engine):
    model = _model(tmp_path, "ok", GOOD0, GOOD1)
    props = _props(tmp_path, LABEL_PROPS)
    code, out, err = _hrc(capsys, str(model), str(props), "--engine", engine)
    assert code == 1 and LABEL in err and re.search(r"^ok +1 ", out, re.M), (out, err)
    # --test: the annotated property errors unexpectedly: FAIL, exit 1 (it was UNSUPPORTED, exit 0)
    code, out, err = _hrc(capsys, str(model), str(props), "--engine", engine, "--test")
    assert code == 1
    assert re.search(rf"^FAIL \S+q\.props:3 bad .*unexpected error: {re.escape(LABEL)}", out, re.M), out
    assert out.strip().splitlines()[-1] == "0 passed, 1 failed, 0 unsupported"


@needs_prism
def test_ask_takes_engine(capsys, tmp_path):
    args = [
        "ask",
        'R{"checks"}=? [ F "end" ]',
        "--robot",
        "high",
        "--strategy",
        "single-round",
        "--mix",
        "0.5",
        "--rounds",
        "3",
        "--json",
    ]
    import json

    got = {}
    for engine in ("storm", "prism", "both"):
        assert main(args + ["--engine", engine]) == 0
        got[engine] = json.loads(capsys.readouterr().out)["answers"]
    (storm,), (prism,) = got["storm"], got["prism"]
    assert storm["engine"] == "storm" and prism["engine"] == "prism"
    assert prism["value"] == pytest.approx(storm["value"], rel=1e-6)
    assert [a["engine"] for a in got["both"]] == ["storm", "prism"]
    assert all(a["error"] is None for a in got["both"])
