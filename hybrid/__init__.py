"""hybrid: SPH coupled with finite-volume, SPH and analytic solutions through interfaces.

The public names below are imported lazily (on first use), so ``import hybrid`` and the
command line stay fast and numba compiles only what a run needs.

A coupled case in a few lines::

    from hybrid import make_standing_wave_fv, Simulation
    model = make_standing_wave_fv(lambda_over_dx=50, re=500.0)   # SPH surface + FV bulk
    Simulation(model, stop_time=10.0).run()
"""
from __future__ import annotations

import importlib
from typing import Any

from hybrid._version import __version__

_PUBLIC = {
    # SPH
    "SPHModel": "hybrid.sph.model",
    "SPHParameters": "hybrid.sph.model",
    "Particles": "hybrid.sph.particles",
    "ParticleKind": "hybrid.sph.particles",
    "Box": "hybrid.sph.neighbours",
    "CellList": "hybrid.sph.neighbours",
    # interfaces
    "Boundary": "hybrid.interfaces.geometry",
    "Interface": "hybrid.interfaces.bands",
    "InterfaceBands": "hybrid.interfaces.bands",
    "pack_particles": "hybrid.interfaces.packing",
    "PackingParameters": "hybrid.interfaces.packing",
    # finite volumes
    "FVBlock": "hybrid.fv.block",
    "FVLayout": "hybrid.fv.layout",
    # coupling
    "ExternalSolution": "hybrid.protocol",
    "FieldSample": "hybrid.protocol",
    "Model": "hybrid.protocol",
    "AnalyticSolution": "hybrid.solutions.analytic",
    "LinearField": "hybrid.solutions.analytic",
    "SPHDomainSolution": "hybrid.coupling.sph_domain",
    "CoupledSPH": "hybrid.coupling.sph_sph",
    "CoupledSPHFV": "hybrid.coupling.sph_fv",
    "mls_interpolate": "hybrid.coupling.mls",
    # cases
    "make_taylor_green": "hybrid.cases.taylor_green",
    "TaylorGreenSolution": "hybrid.solutions.taylor_green",
    "make_poiseuille": "hybrid.cases.poiseuille",
    "PoiseuilleStartup": "hybrid.solutions.poiseuille",
    "make_standing_wave": "hybrid.cases.standing_wave",
    "make_standing_wave_pair": "hybrid.cases.standing_wave",
    "make_standing_wave_fv": "hybrid.cases.standing_wave_fv",
    "make_poiseuille_pair": "hybrid.cases.poiseuille_pair",
    "StandingWaveReference": "hybrid.solutions.standing_wave",
    # scenes: declare a case from its geometry
    **{name: "hybrid.setup" for name in (
        "Scene", "SceneError", "Fluid", "InitialState", "SPH", "FV", "Analytic", "BoundaryPart",
        "Edge", "Body", "NoSlip", "FreeSlip", "FreeSurface", "Velocity", "Outflow", "Periodic",
        "Rectangle", "Polygon", "Disc", "Level", "Union", "Intersection", "Difference")},
    "load_case": "hybrid.setup.scene_file",
    "draw_scene": "hybrid.setup.show",
    "draw_fields": "hybrid.output.fields_figure",
    "Case": "hybrid.simulation.case",
    # running
    "Case": "hybrid.simulation.case",
    "Parameter": "hybrid.simulation.case",
    "declare_case": "hybrid.simulation.case",
    "run_case": "hybrid.simulation.run",
    "get_case": "hybrid.cases.registry",
    "Simulation": "hybrid.simulation",
    "StageTimers": "hybrid.timing",
}

__all__ = ["__version__", *_PUBLIC]


def __getattr__(name: str) -> Any:
    module = _PUBLIC.get(name)
    if module is None:
        raise AttributeError(f"module 'hybrid' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
