"""Jinja environment of the report templates (templates/report/) and the PDF printer.

The HTML is self-contained: the stylesheets are inlined and the figures embedded as PNG
data URIs, so the file opens offline and prints the same anywhere. The PDF is printed from
that HTML by headless Chromium when it is installed; otherwise it is skipped and the reason
is returned for one line of output.
"""

from __future__ import annotations

import base64
import functools
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jinja2
import pandas as pd

from generator.paths import TEMPLATES
from generator.pipeline.markdown import MAX_COLUMNS, markdown_table

REPORT_TEMPLATES = TEMPLATES / "report"
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-quic",
)


@functools.lru_cache(maxsize=1)
def environment() -> jinja2.Environment:
    """One environment per process (compiled templates kept; recompiled when a file changes)."""
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(REPORT_TEMPLATES),
        autoescape=jinja2.select_autoescape(["html.j2", "svg.j2"]),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )
    env.filters["md_table"] = md_table
    env.filters["md_cell"] = md_cell
    env.filters["status_class"] = lambda s: (s or "none").lower()
    return env


def md_cell(v: Any) -> str:
    return str(v).replace("|", "\\|").replace("\n", " ")


def md_table(t: Any) -> str:
    """A report Table as Markdown, split like results/tables when it is too wide."""
    if t.empty:
        return "(none)"
    df = pd.DataFrame([[md_cell(c) for c in r] for r in t.rows], columns=list(t.columns))
    keys = [c for c in ("requirement", "robot", "strategy", "p") if c in df.columns]
    return markdown_table(df, keys=keys if len(df.columns) > MAX_COLUMNS else None)


def data_uri(png: Path) -> str:
    return "data:image/png;base64," + base64.b64encode(png.read_bytes()).decode()


def render(name: str, context: dict[str, Any]) -> str:
    return environment().get_template(name).render(**context)


def css() -> str:
    return "\n".join((REPORT_TEMPLATES / f).read_text() for f in ("report.css", "print.css"))


def chromium() -> str | None:
    """The headless browser: $HRC_CHROMIUM, or chromium / chromium-browser on PATH."""
    env = os.environ.get("HRC_CHROMIUM")
    if env:
        return env if Path(env).exists() else None
    return shutil.which("chromium") or shutil.which("chromium-browser")


@dataclass(frozen=True)
class PdfOutcome:
    path: Path | None
    message: str  # one line: where the PDF is, or why it was not printed


def print_pdf(html: Path, pdf: Path, *, timeout: float = 180.0) -> PdfOutcome:
    exe = chromium()
    if exe is None:
        return PdfOutcome(None, "PDF skipped: chromium not installed (apt-get install chromium)")
    pdf.unlink(missing_ok=True)
    with tempfile.TemporaryDirectory() as profile:
        try:
            proc = subprocess.run(
                [
                    exe,
                    *CHROMIUM_FLAGS,
                    f"--user-data-dir={profile}",
                    "--no-pdf-header-footer",
                    f"--print-to-pdf={pdf}",
                    html.resolve().as_uri(),
                ],
                capture_output=True,
                text=True,
                timeout=timeout,
            )
        except (OSError, subprocess.TimeoutExpired) as exc:
            return PdfOutcome(None, f"PDF skipped: chromium failed ({exc})")
    if not pdf.exists() or pdf.stat().st_size == 0:
        tail = (proc.stderr or "").strip().splitlines()[-1:] or [f"exit {proc.returncode}"]
        return PdfOutcome(None, f"PDF skipped: chromium printed nothing ({tail[0]})")
    return PdfOutcome(pdf, f"PDF: {pdf}")
