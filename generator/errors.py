"""Typed exceptions. Library code raises these; only the CLI turns them into exit codes."""

from __future__ import annotations

__all__ = [
    "CollationError",
    "CrossCheckMismatch",
    "DiffError",
    "EngineError",
    "EngineUnavailable",
    "GameUnsupported",
    "HrcError",
    "Interrupted",
    "InvalidModel",
    "ModelError",
    "ParameterError",
    "PropertyFileError",
    "RecordError",
    "SweepError",
    "UnknownEngine",
]


class HrcError(Exception):
    """Base class: every message is one line naming the file/parameter and what was expected."""


class ParameterError(HrcError):
    """A parameter file has a missing, unknown or out-of-range value."""


class ModelError(HrcError):
    """A rendered model is malformed (probabilities, ranges) or its tables are inconsistent."""


class PropertyFileError(HrcError):
    """A property file could not be read or parsed."""


class EngineError(HrcError):
    """A model-checking engine failed or is unavailable."""


class EngineUnavailable(EngineError):
    """The engine is not installed here; the message says how to get it."""


class InvalidModel(EngineError):
    """The model is one PRISM rejects (an undeclared identifier, probabilities not summing
    to one, negative rates): bad input, exit 2, with PRISM's words whatever the engine."""


class CrossCheckMismatch(EngineError):
    """Two engines disagree beyond the stated tolerance."""


class SweepError(HrcError):
    """A sweep file is malformed."""


class UnknownEngine(EngineError, ValueError):
    """An engine name that is not in the registry (generator/engines/registry.py)."""


class RecordError(HrcError):
    """A sweep record on disk cannot be read: not JSON, missing fields, or its checksum
    does not match its content."""


class CollationError(HrcError):
    """Sweep records cannot be shown in a table without dropping or merging points."""


class DiffError(HrcError):
    """A baseline for `hrc diff` cannot be found or read."""


class GameUnsupported(HrcError):
    """A requirement the game's statistical check cannot evaluate (the reason says why): its
    game verdict is UNSUPPORTED, never a silent skip."""


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM arrived (``hrc`` installs the handlers whatever disposition it
    inherited): raised in the main thread so that every ``finally`` runs (worker processes
    and PRISM JVMs are killed, temporary folders removed); the exit code is 128 + signal."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum
