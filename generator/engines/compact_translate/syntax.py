"""What is specific to the translation's reading of a property: the round counter, the
"instant" rewards, and the exception for a property outside the translated fragment."""

from __future__ import annotations

INSTANT_REWARDS = frozenset({"trust_end", "fatigue_end"})
ROUND_VAR = "r"


class Untranslatable(Exception):
    """The property is outside the translated fragment (check it on the full model)."""
