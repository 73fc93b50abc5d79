"""The one engine registry: names, the engines of each --engine choice, the sweep's point
checkers (storm on the compact fast path, prism on the full model, sim simulating)."""

from __future__ import annotations

import pytest

from generator.engines.prism import PrismEngine
from generator.engines.registry import CHOICES, FastPathChecker, engines_for, get_engine, point_checkers
from generator.engines.sim import SimulationEngine
from generator.engines.storm import StormEngine
from generator.errors import EngineUnavailable, HrcError, UnknownEngine


def test_names():
    assert set(CHOICES) == {"storm", "prism", "both", "sim", "forward"}
    assert isinstance(get_engine("storm"), StormEngine)
    assert isinstance(get_engine("prism"), PrismEngine)
    with pytest.raises(UnknownEngine):
        get_engine("mcsta")
    assert issubclass(UnknownEngine, HrcError) and issubclass(UnknownEngine, ValueError)
    with pytest.raises(UnknownEngine, match="sweep point"):
        engines_for("sim")  # the simulator reads no model file
    with pytest.raises(UnknownEngine, match="sweep point"):
        engines_for("forward")  # nor does forward propagation


def test_point_checkers():
    (storm,) = point_checkers("storm")
    assert isinstance(storm, FastPathChecker) and storm.uses_compact and not storm.statistical
    (sim,) = point_checkers("sim")
    assert isinstance(sim, SimulationEngine) and sim.statistical and not sim.uses_compact
    if PrismEngine().available():
        first, second = point_checkers("both")
        # prism checks the same compact model files as storm (the runner's form)
        assert first.name == "storm" and isinstance(second, FastPathChecker) and second.uses_compact
        assert [e.name for e in engines_for("both")] == ["storm", "prism"]
    else:
        with pytest.raises(EngineUnavailable, match="--engine both"):
            point_checkers("both")
