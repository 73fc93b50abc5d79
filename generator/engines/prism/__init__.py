"""PRISM command-line engine (``prism`` on PATH or ``$PRISM``).

* :mod:`.engine`   -- :class:`PrismEngine`: runs PRISM, isolates failing properties, timeouts;
* :mod:`.commands` -- what PRISM is given: ``-const`` specs, the property file, precision flags;
* :mod:`.results`  -- one printed value and the ``-exportresults`` tables (pure parsers);
* :mod:`.stdout`   -- PRISM's log (pure parser);
* :mod:`.combine`  -- log + CSV export -> one :class:`~generator.engines.base.CheckRun` per binding.
"""

from __future__ import annotations

from generator.engines.prism.combine import combine_prism_output
from generator.engines.prism.commands import prism_const_specs, write_property_file
from generator.engines.prism.engine import PRISM_HINT, PrismEngine, PrismRunError
from generator.engines.prism.results import (
    PrismValue,
    ResultTable,
    parse_prism_value,
    parse_results_comment,
    parse_results_csv,
    parse_results_dataframe,
    parse_results_matrix,
    parse_results_text,
)
from generator.engines.prism.stdout import PrismStdout, parse_prism_stdout

__all__ = [
    "PRISM_HINT",
    "PrismEngine",
    "PrismRunError",
    "PrismStdout",
    "PrismValue",
    "ResultTable",
    "combine_prism_output",
    "parse_prism_stdout",
    "parse_prism_value",
    "parse_results_comment",
    "parse_results_csv",
    "parse_results_dataframe",
    "parse_results_matrix",
    "parse_results_text",
    "prism_const_specs",
    "write_property_file",
]
