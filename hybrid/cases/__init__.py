"""The built-in cases that ``hybrid run CASE`` builds, each registered where it is declared
(the ``*_case`` modules; see :mod:`.registry`).

The solver-importing modules (``taylor_green``, ``standing_wave_fv``, ...) hold the
``make_*`` functions of the Python API and are imported only when their case is built.
"""
from __future__ import annotations

from hybrid.cases.registry import get_case, list_cases, register_case
from hybrid.simulation.case import Case, CaseSpec, Parameter

__all__ = ["Case", "CaseSpec", "Parameter", "get_case", "list_cases", "register_case"]
