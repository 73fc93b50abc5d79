"""What the figures share: colours, line styles, the metrics, a stand-alone Figure."""

from __future__ import annotations

from matplotlib.figure import Figure

from generator.pipeline.plotting import save, style

__all__ = [
    "DEFAULT_FATIGUE_PATTERN",
    "KIND_TITLES",
    "METRICS",
    "ROBOT_STYLES",
    "STRATEGY_COLOURS",
    "TASK_COLOURS",
    "TASK_NAMES",
    "new_figure",
    "save",
    "style",
]

DEFAULT_FATIGUE_PATTERN: tuple[tuple[bool, int], ...] = ((True, 40), (False, 30), (True, 30))
TASK_COLOURS = {"nrm": "tab:blue", "cpx": "tab:red"}
TASK_NAMES = {"nrm": "normal (nrm)", "cpx": "complex (cpx)"}
STRATEGY_COLOURS = {"no-trust": "tab:gray", "single-round": "tab:orange", "multi-round": "tab:green"}
ROBOT_STYLES = {"high": "-", "low": "--"}
METRICS: tuple[str, ...] = ("trust_end", "efficiency", "fatigue_end", "accuracy")
KIND_TITLES = {
    "unchecked": "executed, unchecked",
    "check_success": "checked, success",
    "check_failure": "checked, failure",
    "quit": "robot quits",
}


# --------------------------------------------------------------------------- saving


def new_figure(**kwargs) -> Figure:
    """A stand-alone Figure (no pyplot registry, nothing to close, nothing leaks)."""
    return Figure(**kwargs)
