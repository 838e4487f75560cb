"""Exact and analytic fields, one module per case, in the ``ExternalSolution`` protocol.

Layer 2 of the package (README.md, section Layout): these modules import only numpy, scipy,
the ground floor (:mod:`hybrid.protocol`) and each other, so every solver, interface and
case may use them. Modules are imported where they are used.
"""
