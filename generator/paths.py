"""Every path the toolkit reads or writes by default, in one place.

The repository is the project root: rendered models in ``models/``, Jinja templates in
``templates/``, the user-editable property library in ``properties/`` and everything a run
writes in ``results/``. Parameter and sweep files ship in ``generator/config/``.
"""

from __future__ import annotations

__all__ = [
    "CACHE",
    "CONFIG",
    "DEFAULT_PARAMS",
    "DEFAULT_SWEEP",
    "MODELS",
    "PACKAGE",
    "PROPERTIES",
    "REQUIREMENTS_FILE",
    "RESERVED_SWEEP_NAMES",
    "RESULTS",
    "ROOT",
    "SENSITIVITY_SWEEP",
    "TEMPLATES",
    "sweep_results",
]

import os
from pathlib import Path

from generator.errors import SweepError

PACKAGE = Path(__file__).resolve().parent
ROOT = PACKAGE.parent
CONFIG = PACKAGE / "config"
MODELS = ROOT / "models"
TEMPLATES = ROOT / "templates"
# the property library; HRC_PROPERTIES points every default reader at another folder (a
# user's own library, or a test's copy)
PROPERTIES = Path(os.environ["HRC_PROPERTIES"]) if os.environ.get("HRC_PROPERTIES") else ROOT / "properties"
RESULTS = ROOT / "results"
CACHE = RESULTS / "cache"

DEFAULT_PARAMS = CONFIG / "paper.toml"
DEFAULT_SWEEP = CONFIG / "sweep_paper.toml"
SENSITIVITY_SWEEP = CONFIG / "sweep_sensitivity.toml"
REQUIREMENTS_FILE = PROPERTIES / "requirements.props"

# results/ sub-folders that belong to the paper sweep and the studies: no sweep is named so
RESERVED_SWEEP_NAMES = frozenset(
    {"records", "tables", "figures", "cache", "report", "bench", "beyond", "models", "calibration"}
)


def sweep_results(name: str, source: Path, results: Path | None = None) -> Path:
    """The folder a sweep writes its records, tables and figures under.

    The paper sweep (``generator/config/sweep_paper.toml``) keeps ``results/``; every other
    sweep writes under ``results/<sweep name>/`` by default, so it never overwrites the
    paper's tables. An explicit ``results`` is used as given, except ``results/`` itself
    for a sweep that is not the paper's.
    """
    paper = Path(source).resolve() == DEFAULT_SWEEP.resolve()
    if results is not None:
        if not paper and Path(results).resolve() == RESULTS.resolve():
            raise SweepError(
                f"{source}: --results {results} is the paper sweep's folder; "
                f"omit --results (default {RESULTS / name}) or choose another"
            )
        return Path(results)
    if paper:
        return RESULTS
    if name in RESERVED_SWEEP_NAMES or not name or "/" in name or name.startswith("."):
        raise SweepError(
            f"{source}: sweep name {name!r} cannot be a folder of results/ "
            f"(reserved: {', '.join(sorted(RESERVED_SWEEP_NAMES))}); rename it "
            "in [sweep] name"
        )
    return RESULTS / name
