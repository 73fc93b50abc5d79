"""Model-checking engines behind one interface (see :mod:`generator.engines.base`) and one
registry (:mod:`generator.engines.registry`)."""

from __future__ import annotations

from generator.engines.base import UNSUPPORTED, CheckRun, Engine, PropertyResult
from generator.engines.prism import PrismEngine
from generator.engines.registry import engines_for, get_engine, point_checkers
from generator.engines.storm import StormEngine

__all__ = [
    "UNSUPPORTED",
    "CheckRun",
    "Engine",
    "PropertyResult",
    "PrismEngine",
    "StormEngine",
    "engines_for",
    "get_engine",
    "point_checkers",
]
