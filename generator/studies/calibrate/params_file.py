"""The calibrated parameter file: the base file's text with each fitted (and fixed) value
replaced in place, marked ``[fitted]`` with its default and sensitivity in the comment, under
a generated header. The result is checked: it must load (load_params) to exactly the
candidate's parameters (same digest) and pass the admissibility checks."""

from __future__ import annotations

__all__ = ["TEMPLATE_DIR", "environment", "set_value", "toml_value", "write_calibrated"]

import json
import re
from pathlib import Path
from typing import Any, Mapping, Sequence

import jinja2

from generator.model.params import load_params
from generator.paths import TEMPLATES
from generator.studies.calibrate.admissible import apply, check_admissible
from generator.studies.calibrate.config import CalibrationError

TEMPLATE_DIR = TEMPLATES / "calibration"


def environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(TEMPLATE_DIR)),
        keep_trailing_newline=True,
        undefined=jinja2.StrictUndefined,
        autoescape=False,
    )


def toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    return json.dumps(v)


def _header_line(lines: list[str], table: str) -> int | None:
    pat = re.compile(rf"^\[{re.escape(table)}\]\s*(#.*)?$")
    return next((i for i, ln in enumerate(lines) if pat.match(ln.strip())), None)


def set_value(text: str, dotted: str, value: Any, note: str) -> str:
    """``text`` with the value of ``dotted`` replaced and ``note`` in its comment; a key in an
    inline table (``human.c.nrm``: ``c = { nrm = ..., cpx = ... }`` under ``[human]``) is
    replaced inside it. CalibrationError when the key is not written in the file."""
    lines = text.split("\n")
    parts = dotted.split(".")
    for cut in range(len(parts) - 1, 0, -1):
        h = _header_line(lines, ".".join(parts[:cut]))
        if h is None:
            continue
        rest = parts[cut:]
        if len(rest) > 2:
            continue
        for i in range(h + 1, len(lines)):
            if lines[i].lstrip().startswith("["):
                break
            m = re.match(rf"^(\s*{re.escape(rest[0])}\s*=\s*)([^#]*?)(\s*)(#.*)?$", lines[i])
            if not m:
                continue
            old_comment = (m.group(4) or "").lstrip("# ").strip()
            if len(rest) == 1:
                body = toml_value(value)
            else:
                body, n = re.subn(
                    rf"(\b{re.escape(rest[1])}\s*=\s*)([^,}}\s]+)",
                    lambda mm: mm.group(1) + toml_value(value),
                    m.group(2),
                )
                if n != 1:
                    break
            comment = f"# {note}" + (f" | was: {old_comment}" if old_comment else "")
            lines[i] = f"{m.group(1)}{body}   {comment}"
            return "\n".join(lines)
    raise CalibrationError(
        f"cannot write '{dotted}' into the parameter file text (not a key of a [table] or of an inline table in it)"
    )


def write_calibrated(
    base_file: Path,
    out: Path,
    fitted: Sequence[tuple[str, Any]],
    fixed: Sequence[tuple[str, Any]],
    notes: Mapping[str, str],
    header: Mapping[str, Any],
) -> Path:
    text = base_file.read_text()
    for k, v in fixed:
        text = set_value(text, k, v, "[calibration: fixed] set for every evaluation")
    for k, v in fitted:
        text = set_value(text, k, v, notes[k])
    head = environment().get_template("params_header.toml.j2").render(**header)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(head + text)
    want = apply(load_params(base_file), tuple(fixed) + tuple(fitted))
    got = load_params(out)
    if got.digest() != want.digest():
        raise CalibrationError(f"{out}: the written file does not load to the calibrated parameters (digest differs)")
    reasons = check_admissible(got)
    if reasons:
        raise CalibrationError(f"{out}: not admissible: {reasons[0]}")
    return out
