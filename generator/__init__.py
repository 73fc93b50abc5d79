"""hrc-trust-verify: verification toolkit for Stackelberg trust-based HRC picking.

Data flows one way: parameters (params) -> game tables (game) -> strategies
(strategies) -> rendered PRISM models (render) -> engines (engines) -> records
(sweep) -> tables and figures (collate, figures) -> certification report (report).
"""

__version__ = "0.1.0"
