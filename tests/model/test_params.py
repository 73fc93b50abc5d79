"""Parameter loading and validation: every bad value is a one-line ParameterError that
names the dotted key and what was expected."""

from __future__ import annotations

from pathlib import Path

import pytest

from generator.errors import ParameterError
from generator.model.params import DEFAULT_PARAMS, load_params

DEFAULT_TEXT = DEFAULT_PARAMS.read_text(encoding="utf-8")


def _edited(tmp_path: Path, old: str, new: str, name: str = "edited.toml") -> Path:
    """The default file with exactly one occurrence of `old` replaced by `new`."""
    assert DEFAULT_TEXT.count(old) == 1, f"edit anchor not unique: {old!r}"
    path = tmp_path / name
    path.write_text(DEFAULT_TEXT.replace(old, new), encoding="utf-8")
    return path


def _error(path: Path) -> str:
    with pytest.raises(ParameterError) as info:
        load_params(path)
    msg = str(info.value)
    assert "\n" not in msg, f"message is not one line: {msg!r}"
    assert str(path) in msg, f"message does not name the file: {msg!r}"
    return msg


def test_default_file_loads_with_paper_values():
    p = load_params()
    assert p.rounds == 100
    assert p.accuracy_requirement == 0.9
    assert p.design_task_mixes == (0.9, 0.7, 0.5, 0.3, 0.1)
    # Table 1 of the paper
    assert (p.time_rewards["nrm"].exec_check, p.time_rewards["nrm"].exec_quit, p.time_rewards["nrm"].quit_rexec) == (
        10,
        20,
        18,
    )
    assert (p.time_rewards["cpx"].exec_check, p.time_rewards["cpx"].exec_quit, p.time_rewards["cpx"].quit_rexec) == (
        6,
        20,
        16,
    )
    assert p.robot("high").p_success["cpx"] == 0.8
    assert sorted(p.robots) == ["high", "low"]
    assert p.trust.scenarios["nrm_quit"].sigma == 1.107577
    assert p.fatigue.lam == 0.03
    assert p.strategy.grid_step == 0.01


def test_loading_the_same_text_from_another_path_gives_the_same_digest(tmp_path):
    copy = tmp_path / "copy.toml"
    copy.write_text(DEFAULT_TEXT, encoding="utf-8")
    assert load_params(copy).digest() == load_params().digest()
    changed = _edited(tmp_path, "rounds = 100 ", "rounds = 99 ")
    assert load_params(changed).digest() != load_params().digest()


def test_probability_above_one(tmp_path):
    path = _edited(tmp_path, "p_success = { nrm = 0.98, cpx = 0.80 }", "p_success = { nrm = 0.98, cpx = 1.2 }")
    msg = _error(path)
    assert "'robots.high.p_success.cpx'" in msg
    assert "probability in [0, 1]" in msg and "1.2" in msg


def test_negative_probability(tmp_path):
    path = _edited(tmp_path, "P0 = { nrm = 1.0, cpx = 1.0 }", "P0 = { nrm = -0.1, cpx = 1.0 }")
    msg = _error(path)
    assert "'human.P0.nrm'" in msg and "probability in [0, 1]" in msg


def test_initial_belief_not_summing_to_one(tmp_path):
    path = _edited(
        tmp_path,
        "[0.004, 0.054, 0.242, 0.400, 0.242, 0.054, 0.004]",
        "[0.004, 0.054, 0.242, 0.500, 0.242, 0.054, 0.004]",
    )
    msg = _error(path)
    assert "'trust.initial_belief'" in msg
    assert "summing to 1" in msg and "1.1" in msg


def test_initial_belief_wrong_length(tmp_path):
    path = _edited(tmp_path, "[0.004, 0.054, 0.242, 0.400, 0.242, 0.054, 0.004]", "[0.5, 0.5]")
    msg = _error(path)
    assert "'trust.initial_belief'" in msg and "7 probabilities" in msg


def test_design_task_mix_above_one(tmp_path):
    path = _edited(tmp_path, "design_task_mixes = [0.9, 0.7, 0.5, 0.3, 0.1]", "design_task_mixes = [0.9, 1.5, 0.5]")
    msg = _error(path)
    assert "'game.design_task_mixes'" in msg and "probabilities" in msg and "1.5" in msg


def test_sigma_zero(tmp_path):
    path = _edited(tmp_path, "beta = 1.228636\nsigma = 1.107577", "beta = 1.228636\nsigma = 0")
    msg = _error(path)
    assert "'trust.scenarios.nrm_quit.sigma'" in msg and "[0.01, 100]" in msg


def test_sigma_negative(tmp_path):
    path = _edited(tmp_path, "beta = 1.228636\nsigma = 1.107577", "beta = 1.228636\nsigma = -1.0")
    msg = _error(path)
    assert "'trust.scenarios.nrm_quit.sigma'" in msg and "[0.01, 100]" in msg


def test_unknown_key(tmp_path):
    path = _edited(tmp_path, "rounds = 100 ", "roundz = 3\nrounds = 100 ")
    msg = _error(path)
    assert "unknown key 'game.roundz'" in msg
    assert "rounds" in msg.split("roundz", 1)[1]  # lists the keys that are expected


def test_missing_key(tmp_path):
    path = _edited(tmp_path, "k_rest = 0.1 ", "# k_rest removed ")
    msg = _error(path)
    assert "missing key 'fatigue.k_rest'" in msg


def test_wrong_type(tmp_path):
    path = _edited(tmp_path, "rounds = 100 ", 'rounds = "many" ')
    msg = _error(path)
    assert "'game.rounds'" in msg and "integer" in msg and "'many'" in msg


def test_toml_syntax_error_names_the_file(tmp_path):
    path = _edited(tmp_path, "rounds = 100 ", "rounds = = 100 ", name="broken_syntax.toml")
    msg = _error(path)
    assert "broken_syntax.toml" in msg and "TOML syntax error" in msg


def test_missing_file(tmp_path):
    path = tmp_path / "does_not_exist.toml"
    msg = _error(path)
    assert "cannot read" in msg


def test_replace_changes_one_value_and_validates(params):
    q = params.replace("game.rounds", 2)
    assert q.rounds == 2 and params.rounds == 100
    assert q.fatigue == params.fatigue and q.trust == params.trust
    q = params.replace("trust.scenarios.nrm_quit.sigma", 0.5)
    assert q.trust.scenarios["nrm_quit"].sigma == 0.5
    assert q.trust.scenarios["cpx_quit"] == params.trust.scenarios["cpx_quit"]
    with pytest.raises(ParameterError, match=r"'strategy\.lambda_R'.*probability"):
        params.replace("strategy.lambda_R", 1.5)
    with pytest.raises(ParameterError, match=r"unknown parameter 'game\.roundz'"):
        params.replace("game.roundz", 3)


def test_lambda_times_fmax_must_stay_below_one(params):
    with pytest.raises(ParameterError, match=r"'fatigue\.lambda'"):
        params.replace("fatigue.lambda", 0.1)  # 0.1 * F_max(10) = 1: rewards could vanish
    assert params.replace("fatigue.lambda", 0.09).fatigue.lam == 0.09


# --- physical ranges (issue 19): no value ends in a traceback ----------------------------


def test_a_huge_fatigue_rate_is_one_line_not_an_overflow(tmp_path):
    # fatigue.k_work = 1.5e9 used to end in a 44-line OverflowError traceback
    path = _edited(tmp_path, "k_work = 0.15", "k_work = 1.5e9")
    msg = _error(path)
    assert "'fatigue.k_work'" in msg and "a rate per round in (0, 10]" in msg


def _numeric_keys(raw, prefix=""):
    for k, v in raw.items():
        key = f"{prefix}.{k}" if prefix else k
        if isinstance(v, dict):
            yield from _numeric_keys(v, key)
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            yield key, v


COUNTS = {
    "game.rounds",
    "fatigue.levels",
    "estimator.resolution",
    "strategy.depth",
    "numerics.probability_denominator",
    "numerics.rounding_denominator",
}


def test_no_extreme_value_of_any_parameter_ends_in_a_traceback(params):
    """Every numeric key at 1.5e9, -1.5e9, 1e-300, 10**7 and -1: either a one-line
    ParameterError naming the key, or a model whose tables and three strategies build."""
    from generator.model.game import build_tables
    from generator.model.params import _to_raw
    from generator.model.strategies import strategy

    base = params.replace("game.rounds", 2)
    tried = built = 0
    for key, v in _numeric_keys(_to_raw(params)):
        for value in (1.5e9, -1.5e9, 1e-300, 10**7, -1):
            tried += 1
            try:
                p = base.replace(key, value)
            except ParameterError as exc:
                assert key in str(exc) and "\n" not in str(exc)
                continue
            if value == 10**7 and key in COUNTS:
                continue  # a valid huge count (a 10**7 denominator): slow, not wrong
            tables = build_tables(p, "high")
            for model in ("no-trust", "single-round", "multi-round"):
                strategy(tables, model, 0.5)
            built += 1
    assert tried > 200 and built > 20
