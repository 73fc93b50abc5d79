"""One style and one save for every figure (Markdown tables: pipeline/markdown.py).

Figures are drawn on stand-alone :class:`matplotlib.figure.Figure` objects (no pyplot
state) inside :func:`style` -- matplotlib's default style, whatever the user's matplotlibrc
says, with a fixed ``svg.hashsalt`` -- and written by :func:`save` as PNG and SVG without
dates or software stamps, so the same data give byte-identical files.
"""

from __future__ import annotations

__all__ = ["DPI", "FONT_SIZE", "SVG_HASHSALT", "save", "style"]

import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import matplotlib

# Headless. Figures never touch pyplot, so they work under any backend; switching after
# pyplot is loaded would close other people's figures, so only set it before.
if "matplotlib.pyplot" not in sys.modules:
    matplotlib.use("Agg")

import matplotlib.style  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

DPI = 120
SVG_HASHSALT = "hrc-trust-verify-figures"
FONT_SIZE = 9


@contextmanager
def style(*, font_size: float = FONT_SIZE) -> Iterator[None]:
    """matplotlib's default style plus fixed SVG ids; draw and save inside it."""
    with (
        matplotlib.style.context("default"),
        matplotlib.rc_context({"svg.hashsalt": SVG_HASHSALT, "svg.fonttype": "path", "font.size": font_size}),
    ):
        yield


def save(fig: Figure, out_dir: str | Path, stem: str, *, svg: bool = True, font_size: float = FONT_SIZE) -> list[Path]:
    """Write ``<stem>.png`` (and ``<stem>.svg``) into ``out_dir`` (created); the paths.
    ``font_size`` must be the one the figure was drawn with (tick labels are made at save)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / f"{stem}.png"] + ([out / f"{stem}.svg"] if svg else [])
    with style(font_size=font_size):
        fig.savefig(paths[0], dpi=DPI, format="png", metadata={"Software": None})
        if svg:
            fig.savefig(paths[1], format="svg", metadata={"Date": None, "Creator": None})
    fig.clear()
    return paths
