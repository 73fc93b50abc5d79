"""Phase timings of ``hrc verify`` (wall and CPU seconds), for its summary and `make bench`;
measurements only, nothing asserts them."""

from __future__ import annotations

__all__ = ["Clock", "Phase", "cpu_seconds"]

import contextlib
import resource
import time
from collections.abc import Iterator
from dataclasses import dataclass


@dataclass(frozen=True)
class Phase:
    """How long one step took: wall seconds, and CPU seconds of this process and the
    children it waited for (sweep workers, PRISM, Chromium), so that a run on a loaded
    machine can still be read (CPU / wall > 1: the step used more than one core)."""

    name: str
    seconds: float
    cpu_seconds: float


def cpu_seconds() -> float:
    """User + system CPU seconds of this process and of its children that have ended."""
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


class Clock:
    """Phases in the order they ran: ``with clock("sweep"): ...``, or laps: ``clock.lap("sweep")``
    ends the phase that began at the previous lap (or at the clock's start), so that laps
    account for every second."""

    def __init__(self) -> None:
        self.phases: list[Phase] = []
        self._t, self._c = time.perf_counter(), cpu_seconds()

    def lap(self, name: str, ran: bool = True) -> None:
        """End phase ``name`` now; ``ran=False`` (a step that was skipped) leaves its few
        milliseconds to the next lap."""
        if not ran:
            return
        t, c = time.perf_counter(), cpu_seconds()
        self.phases.append(Phase(name, t - self._t, c - self._c))
        self._t, self._c = t, c

    @contextlib.contextmanager
    def __call__(self, name: str) -> Iterator[None]:
        t, c = time.perf_counter(), cpu_seconds()
        try:
            yield
        finally:
            self.phases.append(Phase(name, time.perf_counter() - t, cpu_seconds() - c))
