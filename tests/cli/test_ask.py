"""`hrc ask`: one question on the paper's models, every robot x strategy x design mix; the
values are those of the full model (checked directly with stormpy here), a second ask is
answered from the cache, bad input is one clear line."""

from __future__ import annotations

import json
from fractions import Fraction

import pytest

stormpy = pytest.importorskip("stormpy")

import generator.pipeline.ask as ask_mod  # noqa: E402
from generator.cli.main import main  # noqa: E402
from generator.errors import SweepError  # noqa: E402
from generator.pipeline.ask import ask  # noqa: E402

Q = "P=? [ F (r<2 & ah=2 & out=2) ]"


@pytest.fixture(autouse=True)
def own_cache(tmp_path, monkeypatch):
    monkeypatch.setattr(ask_mod, "CACHE", tmp_path / "cache")


def _full_value(robot: str, mix: float, x: int, text: str, rounds: int) -> float:
    from generator.model.game import build_tables
    from generator.model.params import load_params
    from generator.render.prism import render_model

    tables = build_tables(load_params().replace("game.rounds", rounds), robot)
    m = render_model(tables, "dtmc", mix, ask_mod.CACHE.parent)
    m.path.write_text(m.text)
    prog, _ = stormpy.instantiate_constants(
        stormpy.parse_prism_program(str(m.path)), {"x": x, "p": stormpy.Rational(str(mix))}
    )
    prop = stormpy.parse_properties(text, prog)
    model = stormpy.build_model[stormpy.Rational](prog, prop)
    return Fraction(str(stormpy.model_checking(model, prop[0]).get_value(model.initial_states[0])))


def test_ask_equals_the_full_model(capsys):
    assert main(["ask", Q, "--rounds", "3", "--robot", "high", "--mix", "0.5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["rounds"] == 3 and len(out["answers"]) == 3
    for a in out["answers"]:
        assert a["form"] == "compact" and not a["cached"]
        assert a["value"] == pytest.approx(float(_full_value("high", 0.5, a["x"], Q, 3)), rel=1e-9, abs=1e-12)
    # again: every answer from the cache, same values
    assert main(["ask", Q, "--rounds", "3", "--robot", "high", "--mix", "0.5", "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert all(a["cached"] for a in again["answers"])
    assert [a["value"] for a in again["answers"]] == [a["value"] for a in out["answers"]]


def test_ask_table_covers_robots_strategies_mixes(capsys):
    assert main(["ask", 'R{"checks"}=? [ C<=7 ]', "--rounds", "2"]) == 0
    text = capsys.readouterr().out
    lines = text.splitlines()
    assert "p=0.9" in lines[1] and "p=0.1" in lines[1]
    rows = [ln for ln in lines[3:] if ln.startswith(("high", "low"))]
    assert len(rows) == 6 and all(len(r.split()) == 2 + 5 for r in rows)
    assert "30 points" in text


def test_untranslatable_questions_go_to_the_full_model():
    res = ask("P=? [ F (trust>=6 & F trust<3) ]", robots=["high"], strategies=["2"], mixes=[0.5], rounds=2)
    [a] = res.answers
    assert a.form == "full" and a.result.error is None and 0 <= a.result.value <= 1


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"robots": ["medium"]}, "robot 'medium'"),
        ({"strategies": ["greedy"]}, "strategy 'greedy'"),
        ({"rounds": 0}, "--rounds 0"),
    ],
)
def test_bad_input_is_one_clear_line(kwargs, match):
    with pytest.raises(SweepError, match=match):
        ask(Q, **kwargs)


def test_not_a_question():
    with pytest.raises(SweepError, match="expected a P or R operator"):
        ask("trust=1")
    with pytest.raises(SweepError, match="expected a P or R operator"):
        ask('trust=1 & (P=? [ F "a" ])')  # parses, but is not an operator
