"""Two verdicts per requirement and point -- the finite model's and the game's -- and the one
rule that combines them (issue 26, docs/game-verdicts.md).

The finite-model verdict (props/requirements.Verdict: exact or sound bounds on the finite
DTMC) and the game verdict (statistical model checking of the same formula on the paper's
game, pipeline/game_verdicts.py) combine as follows:

* a requirement passes when the finite model passes and the game does not refute it at the
  stated confidence (game PASS, UNDECIDED or UNSUPPORTED);
* model PASS and game FAIL is a FAIL naming both (a disagreement);
* a finite-model verdict that is INCONCLUSIVE (its margin inside the measured approximation
  error) takes the game's decision when the test decides (PASS or FAIL), else stays
  INCONCLUSIVE;
* a finite FAIL stays FAIL, an ERROR of either layer is an ERROR;
* a requirement marked ``// LAYER: game`` in the requirements file is decided by the game
  alone (UNDECIDED -> INCONCLUSIVE; UNSUPPORTED -> ERROR: nothing would check it).
Expected failures (XFAIL) apply to the combined verdict.
"""

from __future__ import annotations

__all__ = ["GameEvidence", "LAYERS", "combine", "read_layers"]

import re
from dataclasses import dataclass
from pathlib import Path

from generator.errors import PropertyFileError
from generator.props.files import read_properties

LAYERS = ("both", "game")
_COMMENT = re.compile(r"^\s*//\s?(.*)$")
_LAYER = re.compile(r"^LAYER\s*:\s*(\S*)\s*$")


@dataclass(frozen=True)
class GameEvidence:
    """A requirement's game verdict at one point (what game_verdicts.csv holds)."""

    status: str  # PASS | FAIL | UNDECIDED | UNSUPPORTED | ERROR
    paths: int
    estimate: float | None
    lower: float | None
    upper: float | None
    confidence: float | None  # of [lower, upper], over every look
    method: str  # Clopper-Pearson | empirical Bernstein | ""
    reason: str  # what the formula is read as, or why it is not

    def text(self) -> str:
        if self.status in ("UNSUPPORTED", "ERROR"):
            return f"game {self.status} ({self.reason})"
        return (
            f"game {self.status} (estimate {self.estimate:.6g}, [{self.lower:.6g}, "
            f"{self.upper:.6g}] at {self.confidence:.0%}, {self.paths} paths, {self.method})"
        )


def combine(finite: str, game: GameEvidence | None, layer: str = "both") -> tuple[str, str]:
    """(PASS | FAIL | INCONCLUSIVE | ERROR, why) of the two layers, before expected failures;
    ``finite`` is the finite model's status before them (PASS, FAIL, INCONCLUSIVE, ERROR)."""
    g = game.status if game is not None else "MISSING"
    gtext = game.text() if game is not None else "no game verdict"
    if layer == "game":
        if g in ("PASS", "FAIL"):
            return g, f"game-only requirement: {gtext}"
        return ("INCONCLUSIVE" if g == "UNDECIDED" else "ERROR"), f"game-only requirement, {gtext}"
    if finite == "ERROR":
        return "ERROR", "the finite model's check failed" + (f"; {gtext}" if game else "")
    if g == "ERROR":
        return "ERROR", gtext
    if finite == "FAIL":
        return "FAIL", "finite model FAIL" + (f"; {gtext}" if game else "")
    if finite == "PASS":
        if g == "FAIL":
            return "FAIL", f"disagreement: finite model PASS, {gtext}"
        return "PASS", "finite model PASS" + (f"; {gtext}" if game else "")
    if finite == "INCONCLUSIVE" and g in ("PASS", "FAIL"):
        return g, f"finite model INCONCLUSIVE, decided by the {gtext}"
    return "INCONCLUSIVE", f"finite model {finite}; {gtext}"


def read_layers(path: Path) -> dict[str, str]:
    """{requirement name: layer} from ``// LAYER: game`` lines in the comment block directly
    above a property ("both" when absent); any other value is a PropertyFileError naming
    file:line."""
    path = Path(path)
    lines = path.read_text().splitlines()
    out: dict[str, str] = {}
    for prop in read_properties(path=path):
        layer = "both"
        j = prop.line - 1
        while j >= 1 and _COMMENT.match(lines[j - 1]):
            body = _COMMENT.match(lines[j - 1]).group(1).strip()
            if body.startswith("LAYER"):
                m = _LAYER.match(body)
                if not m or m.group(1) not in LAYERS:
                    raise PropertyFileError(
                        f"{path.name}:{j}: expected '// LAYER: game' (or 'both'), got {lines[j - 1].strip()!r}"
                    )
                layer = m.group(1)
            j -= 1
        out[prop.name] = layer
    return out
