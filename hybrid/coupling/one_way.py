"""An SPH domain driven one way by an FV layout that never sees it.

The two-way pair (:mod:`hybrid.coupling.sph_fv`) closes a loop: the FV's fringe takes the
SPH field, the SPH's ghosts take the FV field. Reading the ghosts of some interfaces from
an FV solution that computes the whole flow on its own (a body held by direct forcing,
:mod:`hybrid.fv.solid`) opens that loop there: what the SPH then does is its own answer
to a given outer flow, and comparing it with the two-way run tells the SPH's share of a
coupled result from the loop's (docs/decisions.md, "The SPH driven one way by the FV
alone"). The ghosts see that FV field as the two-way pair's do: interpolated at
``order`` (biquadratic by default, as where flow crosses), its pressure mapped to the
weakly compressible equation of state and, with ``relative_pressure``, taken relative
to its mean over the bands' seed points.

A band may take only u, v or only p that way (``fields``), the rest from the source it had:
which of the fields a loop runs through.

Stepping: the FV layout first over ``[t, t + dt]``, then the SPH sub-cycles against its
field interpolated in time within that step (:func:`step_one_way`).
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from hybrid.coupling.pressure import AsWeaklyCompressible, RelativeToReference
from hybrid.coupling.sph_fv import CoupledSPHFV, GhostView
from hybrid.coupling.substeps import advance_to, substeps_within
from hybrid.protocol import FieldSample


FIELDS = ("all", "velocity", "pressure")
"""What a band fed one way takes from the FV layout: everything, only u and v, or only p
(the rest from the source it had, a two-way pair's for instance): which of the fields a
loop runs through."""


class SplitFields:
    """u, v from one solution and p from another, sampled at the same points and time."""

    def __init__(self, velocity_source, pressure_source) -> None:
        self.velocity_source, self.pressure_source = velocity_source, pressure_source

    def sample(self, x: np.ndarray, y: np.ndarray, t: float) -> FieldSample:
        moving = self.velocity_source.sample(x, y, t)
        return FieldSample(p=self.pressure_source.sample(x, y, t).p, u=moving.u, v=moving.v)


def feed_bands_one_way(sph, bands, fv, interfaces: Sequence[int] | None = None, order: int = 2,
                       relative_pressure: bool = True,
                       fields: str | Sequence[str] = "all") -> RelativeToReference | GhostView:
    """Point the ghosts of ``interfaces`` (default all) of ``bands`` at ``fv`` for the
    ``fields`` (one of :data:`FIELDS`, or one per interface); return the view they read,
    whose cached pressure level :func:`step_one_way` forgets after each FV step. The level
    is taken over the seed points of every band, fed or not, so that a band fed one way and
    one fed two ways see their pressures on the same footing."""
    count = len(bands.interfaces)
    chosen = list(range(count)) if interfaces is None else [int(k) for k in interfaces]
    if not chosen or any(not 0 <= k < count for k in chosen):
        raise ValueError(f"interfaces={interfaces!r}: give indices in [0, {count - 1}]")
    per_band = [fields] * len(chosen) if isinstance(fields, str) else list(fields)
    if len(per_band) != len(chosen) or any(f not in FIELDS for f in per_band):
        raise ValueError(f"fields={fields!r}: give one of {FIELDS}, or one per interface ({len(chosen)})")
    if order not in (1, 2):
        raise ValueError(f"order={order!r} must be 1 (bilinear) or 2 (biquadratic)")
    view: RelativeToReference | GhostView = GhostView(fv, order=order)
    if relative_pressure:
        view = RelativeToReference(view, np.concatenate([s[0] for s in bands.seed_points]),
                                   np.concatenate([s[1] for s in bands.seed_points]))
    for k, what in zip(chosen, per_band):
        one_way = AsWeaklyCompressible(view, sph.params.rho0, sph.params.c0)
        own = bands.interfaces[k].source
        bands.interfaces[k].source = {"all": one_way, "velocity": SplitFields(one_way, own),
                                      "pressure": SplitFields(own, one_way)}[what]
    bands.set_external_values(sph, sph.time)
    return view


def step_one_way(sph, fv, view, dt: float) -> int:
    """The FV layout over ``dt``, then ``sph`` to the same time; returns the number of SPH
    steps. ``sph`` is an SPH model (stepped in equal steps no longer than its stable step) or
    a two-way pair (:class:`~hybrid.coupling.sph_fv.CoupledSPHFV`, which sub-cycles its
    SPH itself; 0 returned): the bands it feeds one way read within the step just taken."""
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt={dt} must be a finite number > 0")
    if abs(fv.time - sph.time) > 1e-9 * max(1.0, abs(fv.time)):
        raise ValueError(f"the FV layout (t={fv.time}) and the SPH (t={sph.time}) must be at the same time")
    fv.step(dt)
    if isinstance(view, RelativeToReference):
        view.invalidate()
    if isinstance(sph, CoupledSPHFV):
        sph.step(dt)
        return 0
    steps = substeps_within(dt, sph.stable_dt())
    advance_to(sph, fv.time, steps)
    return steps
