"""Every path the toolkit reads or writes by default, in one place.

The repository is the project root: rendered models in ``models/``, Jinja templates in
``templates/``, the user-editable property library in ``properties/`` and everything a run
writes in ``results/``. Parameter and sweep files ship in ``generator/config/``.
"""

from __future__ import annotations

from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
ROOT = PACKAGE.parent
CONFIG = PACKAGE / "config"
MODELS = ROOT / "models"
TEMPLATES = ROOT / "templates"
PROPERTIES = ROOT / "properties"
RESULTS = ROOT / "results"
CACHE = RESULTS / "cache"

DEFAULT_PARAMS = CONFIG / "paper.toml"
DEFAULT_SWEEP = CONFIG / "sweep_paper.toml"
SENSITIVITY_SWEEP = CONFIG / "sweep_sensitivity.toml"
REQUIREMENTS_FILE = PROPERTIES / "requirements.props"
