"""What an engine is doing right now, for a progress line: engine, model, size, since when.

Engines announce each long step (building a model, checking a property, a PRISM call) with
:func:`doing`; whoever shows progress installs a sink with :func:`set_sink` (the sweep's
workers write it to a small file that the sweep's progress bar reads,
:mod:`generator.pipeline.progress`). Without a sink nothing is recorded and the cost is one
function call.
"""

from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass, replace
from typing import Callable, Iterator

QUIET_SECONDS = 3.0
"""An engine step shorter than this is not shown (a progress line that flickers says nothing)."""


@dataclass(frozen=True)
class Activity:
    engine: str  # "storm", "prism", ...
    model: str  # the model file's name
    phase: str  # "building", "property trust_end", "PRISM -exact at bound", ...
    states: int | None  # model size, once known
    started: float  # time.time() when the step began

    def line(self, now: float | None = None) -> str:
        """``prism: PRISM -exact at bound, 611,024 states, hrc_high_p0.5.pm, 42 s``."""
        size = f", {self.states:,} states" if self.states is not None else ""
        elapsed = (time.time() if now is None else now) - self.started
        return f"{self.engine}: {self.phase}{size}, {self.model}, {elapsed:.0f} s"


Sink = Callable[["Activity | None"], None]
_sink: Sink | None = None
_current: Activity | None = None


def set_sink(sink: Sink | None) -> None:
    """Where activities go (None: nowhere)."""
    global _sink
    _sink = sink


def _emit(act: Activity | None) -> None:
    global _current
    _current = act
    if _sink is not None:
        _sink(act)


@contextlib.contextmanager
def doing(engine: str, model: str, phase: str, *, states: int | None = None) -> Iterator[None]:
    """Announce one step for the time of the ``with`` block; the step before it is shown
    again afterwards."""
    before = _current
    _emit(Activity(engine, model, phase, states, time.time()))
    try:
        yield
    finally:
        _emit(before)


def sized(states: int | None) -> None:
    """The current step's model size, once it is known."""
    if _current is not None and states is not None:
        _emit(replace(_current, states=int(states)))
