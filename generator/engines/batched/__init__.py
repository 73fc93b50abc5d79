"""The batched engine: every query of a point from one computation on Storm's own model.

``arrays`` (Storm's built DTMC as numpy/scipy arrays), ``direct`` and ``direct_program`` (the
same arrays from Storm's parsed program explored with numpy, for programs whose variables span
DIRECT_FROM valuations or more: the compact spells model in 1.5 s where Storm takes 6-7 s),
``evaluate`` (the queries read into a
pass, backward passes for nested operators), ``passes`` (the forward pass), ``engine`` (the Storm engine
wrapper: one build, the batched fragment in one pass, Storm's per-property check for the
rest and, with ``reference``, for everything as a cross-check).
"""

from __future__ import annotations

from generator.engines.batched.engine import BatchedStormEngine, Explained, explain, explain_on_fast_path, same_value

__all__ = ["BatchedStormEngine", "Explained", "explain", "explain_on_fast_path", "same_value"]
