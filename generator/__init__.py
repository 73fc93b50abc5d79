"""hrc-trust-verify: verification toolkit for Stackelberg trust-based HRC picking.

Data flows one way: parameters (params) -> game tables (game) -> strategies
(strategies) -> rendered PRISM models (render) -> engines (engines) -> records
(sweep) -> tables and figures (collate, figures) -> certification report (report).
"""

__all__ = ["__version__", "code_digest"]

import functools
import hashlib
from pathlib import Path

__version__ = "0.1.0"


@functools.lru_cache(maxsize=1)
def code_digest() -> str:
    """SHA-256 (first 16 hex digits) of every Python source of this package, in path order.

    Part of every cache key (sweep records, `hrc ask` answers, the approximation table), so
    an answer computed by other code -- an earlier checkout, a fixed bug -- is recomputed
    rather than reused; `__version__` alone does not change between commits."""
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        h.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()[:16]
