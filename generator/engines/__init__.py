"""Model-checking engines behind one interface (see :mod:`generator.engines.base`)."""

from __future__ import annotations

from generator.engines.base import UNSUPPORTED, CheckRun, Engine, PropertyResult
from generator.engines.prism import PrismEngine
from generator.engines.storm import StormEngine

__all__ = ["UNSUPPORTED", "CheckRun", "Engine", "PropertyResult", "PrismEngine", "StormEngine", "get_engine"]


def get_engine(name: str) -> Engine:
    """``"storm"`` or ``"prism"`` with default settings."""
    if name == "storm":
        return StormEngine()
    if name == "prism":
        return PrismEngine()
    raise ValueError(f"unknown engine {name!r} (storm, prism)")
