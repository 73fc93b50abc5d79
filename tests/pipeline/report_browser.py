"""Headless Chromium helpers for the report tests: measure a page's layout, print a PDF."""

from __future__ import annotations

import html
import json
import re
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Any

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
]

# Runs on "load" and writes what it measured into <body data-probe="...">.
PROBE = """<script>
window.addEventListener('load', () => {
  const r = {};
  const banner = document.getElementById('summary');
  if (banner) {
    const b = banner.getBoundingClientRect();
    r.bannerTop = b.top + window.scrollY; r.bannerBottom = b.bottom + window.scrollY;
    r.bannerClass = banner.className;
    r.bannerText = banner.querySelector('.verdict').firstChild.textContent.trim();
  }
  r.scrollWidth = document.documentElement.scrollWidth; r.innerWidth = window.innerWidth;
  r.height = document.documentElement.scrollHeight;
  r.images = [...document.images].map(i => [i.alt, i.complete ? i.naturalWidth : 0]);
  const hrefs = [...document.querySelectorAll('a')].map(a => a.getAttribute('href') || '');
  r.links = hrefs.length;
  r.internal = hrefs.filter(h => h.startsWith('#')).length;
  r.broken = hrefs.filter(h => h.startsWith('#') &&
                           !document.getElementById(decodeURIComponent(h.slice(1))));
  r.other = hrefs.filter(h => !h.startsWith('#'));
  r.cells = [...document.querySelectorAll('table.matrix td.cell')].map(td =>
      [td.className, getComputedStyle(td).backgroundColor, td.textContent.trim()]);
  document.body.setAttribute('data-probe', JSON.stringify(r));
});
</script></body>"""


def probe(page: Path, *, width: int = 1280, height: int = 800) -> dict[str, Any]:
    """Open a copy of ``page`` (same folder, so relative links resolve) with the probe."""
    copy = page.with_name(f".probe_{page.name}")
    copy.write_text(page.read_text().replace("</body>", PROBE))
    try:
        with tempfile.TemporaryDirectory() as profile:
            out = subprocess.run(
                [
                    CHROMIUM,
                    *FLAGS,
                    f"--user-data-dir={profile}",
                    f"--window-size={width},{height}",
                    "--dump-dom",
                    copy.as_uri(),
                ],
                capture_output=True,
                text=True,
                timeout=120,
            )
    finally:
        copy.unlink(missing_ok=True)
    m = re.search(r'data-probe="([^"]*)"', out.stdout)
    assert m, out.stderr[-800:]
    return json.loads(html.unescape(m.group(1)))


def screenshot(page: Path, png: Path, *, width: int = 1280, height: int = 800) -> Path:
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run(
            [
                CHROMIUM,
                *FLAGS,
                f"--user-data-dir={profile}",
                f"--window-size={width},{height}",
                f"--screenshot={png}",
                page.as_uri(),
            ],
            capture_output=True,
            timeout=120,
        )
    return png


def pdf_pages(pdf: Path) -> int:
    """Pages of a PDF, counted two ways that must agree: its page objects (/Type /Page, not
    /Pages) and the /Count of the root page tree (the largest /Count)."""
    data = pdf.read_bytes()
    objects = len(re.findall(rb"/Type\s*/Page(?![a-zA-Z])", data))
    counts = [int(c) for c in re.findall(rb"/Count\s+(\d+)", data)]
    assert counts and max(counts) == objects, (objects, counts)
    return objects
