"""The two-layer gate (issue 26): the combination rule, and the `// LAYER: game` marker."""

from __future__ import annotations

import pytest

from generator.errors import PropertyFileError
from generator.props.layers import GameEvidence, combine, read_layers


def _game(status: str) -> GameEvidence:
    decided = status in ("PASS", "FAIL", "UNDECIDED")
    return GameEvidence(
        status,
        1000 if decided else 0,
        0.5 if decided else None,
        0.4 if decided else None,
        0.6 if decided else None,
        0.98 if decided else None,
        "Clopper-Pearson" if decided else "",
        "why" if not decided else "fraction of paths",
    )


@pytest.mark.parametrize(
    "finite, game, layer, status",
    [
        ("PASS", "PASS", "both", "PASS"),
        ("PASS", "UNDECIDED", "both", "PASS"),  # not refuted
        ("PASS", "UNSUPPORTED", "both", "PASS"),  # not refuted (and shown)
        ("PASS", "FAIL", "both", "FAIL"),  # a disagreement is a FAIL
        ("FAIL", "PASS", "both", "FAIL"),  # the finite model must pass
        ("INCONCLUSIVE", "PASS", "both", "PASS"),  # decided by the game's test
        ("INCONCLUSIVE", "FAIL", "both", "FAIL"),
        ("INCONCLUSIVE", "UNDECIDED", "both", "INCONCLUSIVE"),
        ("ERROR", "PASS", "both", "ERROR"),
        ("PASS", "ERROR", "both", "ERROR"),
        ("FAIL", "PASS", "game", "PASS"),  # game-only: the finite layer is not asked
        ("PASS", "FAIL", "game", "FAIL"),
        ("PASS", "UNDECIDED", "game", "INCONCLUSIVE"),
        ("PASS", "UNSUPPORTED", "game", "ERROR"),  # nothing would check it
    ],
)
def test_the_rule(finite, game, layer, status):
    got, why = combine(finite, _game(game), layer)
    assert got == status
    if (finite, game) == ("PASS", "FAIL") and layer == "both":
        assert "finite model PASS" in why and "game FAIL" in why


def test_no_game_verdict_keeps_the_finite_one_and_a_game_only_one_errs():
    assert combine("PASS", None)[0] == "PASS"
    assert combine("INCONCLUSIVE", None)[0] == "INCONCLUSIVE"
    assert combine("PASS", None, "game")[0] == "ERROR"


def test_layer_lines(tmp_path):
    f = tmp_path / "r.props"
    f.write_text('// RATIONALE: x\n// LAYER: game\n"a": P>=0.5 [ F "end" ];\n\n"b": P>=0.5 [ F "end" ];\n')
    assert read_layers(f) == {"a": "game", "b": "both"}
    f.write_text('// LAYER: games\n"a": P>=0.5 [ F "end" ];\n')
    with pytest.raises(PropertyFileError, match=r"r.props:1: expected '// LAYER: game'"):
        read_layers(f)
