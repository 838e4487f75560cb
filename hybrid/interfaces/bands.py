"""Interfaces: bands of ghost particles that carry an external solution (paper sections II-III).

An :class:`Interface` is an oriented boundary polyline (fluid on its right), the band width
S_k behind it and the :class:`~hybrid.protocol.ExternalSolution` that fills it.
:class:`InterfaceBands` attaches a set of interfaces to an :class:`~hybrid.sph.model.SPHModel`
as one boundary hook:

* set-up: every non-wall particle is classified (fluid, ghost of the closest interface,
  frozen, deleted), the ghost count N0_k of each band recorded and the band covered with
  seed points of the particle lattice;
* every RK4 stage (``prepare_stage``): ghost p, u, v come from the external solution at the
  stage positions and time, rho from the state equation; the SPH integrator moves the ghosts
  with that velocity, so they are fully Lagrangian;
* every step (``end_step``): crossings (ghost to fluid when phi turns positive, fluid to
  ghost when it turns negative), removal of ghosts farther than S_k, and the filling check:
  when a band's ghost count falls below N0_k by more than ``fill_threshold`` the missing ghosts
  are seeded at the emptiest lattice points (ascending kernel sum), the band is packed with
  everything else held, and the external values are interpolated again on the moved ghosts.

An interface with ``manage_filling=False`` skips removal, seeding and packing: right for a
band whose flux is periodic in time and wide enough to hold the particle excursion (the
standing wave). With no interface attached a model runs none of this code.
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from hybrid.protocol import ExternalSolution
from hybrid.interfaces.geometry import (
    DELETED,
    FLUID,
    Boundary,
    BoundarySet,
    select_emptiest,
)
from hybrid.interfaces.packing import PackingParameters, pack_particles
from hybrid.sph.neighbours import CellList
from hybrid.sph.particles import ParticleKind

logger = logging.getLogger(__name__)

BAND_PACKING = PackingParameters(energy_tolerance=1e-2, max_iterations=100)
"""Packing of a band after seeding starts from a nearly regular set (only the seeds are
out of place) and runs every few steps, so it stops earlier than a domain packing: on the
disordered-band test this tolerance still lowers the kernel-sum spread about 30x."""


@dataclass
class Interface:
    """One interface: boundary, band width S_k, the solution in its band, filling policy."""

    boundary: Boundary
    source: ExternalSolution
    band_width: float
    fill_threshold: float = 0.03
    manage_filling: bool = True
    seed_region: tuple[float, float, float, float] | None = None
    """(xmin, xmax, ymin, ymax): seeds only inside it, and packing keeps the band inside it."""
    name: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.boundary, Boundary):
            raise ValueError(f"boundary must be a Boundary, got {type(self.boundary).__name__}")
        if not hasattr(self.source, "sample"):
            raise ValueError(f"source must implement sample(x, y, t), got {type(self.source).__name__}")
        if not (math.isfinite(self.band_width) and self.band_width > 0):
            raise ValueError(f"band_width={self.band_width} must be a finite number > 0")
        if not 0.0 < self.fill_threshold < 0.5:
            raise ValueError(f"fill_threshold={self.fill_threshold} must be in (0, 0.5)")


@dataclass
class BandRecord:
    """Per-interface bookkeeping: running totals and extremes over the whole run (restored
    on restart) and the ghost count before and after the filling check of every step this
    process ran (``counts_before`` / ``counts_after``, for diagnostics; not in a checkpoint,
    which would grow with every step)."""

    initial_count: int
    counts_before: list[int] = field(default_factory=list)
    counts_after: list[int] = field(default_factory=list)
    seeded: int = 0
    removed: int = 0
    to_fluid: int = 0
    to_ghost: int = 0
    corrections: int = 0
    packing_iterations: int = 0
    largest_lack_before: int = 0
    largest_excess: int = 0
    largest_lack_after: int = 0

    def count_before(self, count: int) -> None:
        self.counts_before.append(count)
        self.largest_lack_before = max(self.largest_lack_before, self.initial_count - count)
        self.largest_excess = max(self.largest_excess, count - self.initial_count)

    def count_after(self, count: int) -> None:
        self.counts_after.append(count)
        self.largest_lack_after = max(self.largest_lack_after, self.initial_count - count)


INFLOW_RAMP = 0.05
"""The normal speed, as a fraction of the model's velocity scale, over which a ghost's
pressure passes from the external one (no inflow) to the fluid's (``inflow_pressure``)."""


def inflow_weight(normal_x: np.ndarray, normal_y: np.ndarray, u: np.ndarray, v: np.ndarray,
                  ramp: float) -> np.ndarray:
    """``clip((u, v) . n / ramp, 0, 1)``: 1 where the flow enters along the unit normal
    ``n`` (towards the fluid) by at least ``ramp``, 0 where it leaves or runs along."""
    if not ramp > 0:
        raise ValueError(f"ramp={ramp} must be > 0")
    return np.clip((u * normal_x + v * normal_y) / ramp, 0.0, 1.0)


class InterfaceBands:
    """The boundary hook that runs a set of interfaces on one SPH model. ``inflow_pressure``
    (None: the external pressure on every ghost) gives the ghosts where the external flow
    enters the fluid the fluid's own pressure: a callable ``(model, x, y, mirror_x,
    mirror_y) -> p`` extrapolating it to the ghosts from their mirror points across the
    interface (:func:`hybrid.coupling.inflow_pressure.mirrored_pressure`), weighed in by
    :func:`inflow_weight`."""

    def __init__(
        self,
        model,
        interfaces: Sequence[Interface],
        *,
        fluid_inside: bool | None = None,
        lattice_origin: tuple[float, float] | None = None,
        packing: PackingParameters | None = None,
        tangential_shifting: bool = False,
        inflow_pressure: Callable | None = None,
    ) -> None:
        if not interfaces:
            raise ValueError("interfaces: give at least one Interface")
        if inflow_pressure is not None and not callable(inflow_pressure):
            raise ValueError(f"inflow_pressure={inflow_pressure!r} must be None or a callable "
                             "(model, x, y, mirror_x, mirror_y) -> p")
        self.inflow_pressure = inflow_pressure
        self.extrapolated_ghosts = 0
        """Ghost samples whose pressure came (wholly or in part) from the fluid, over the run."""
        self.interfaces = list(interfaces)
        params = model.params
        # The model's box, not one of the bands' own: a band whose distances wrapped
        # differently from the particles' neighbour search would classify and seed across a
        # seam the fluid does not have.
        self.boundary_set = BoundarySet([i.boundary for i in self.interfaces], params.box,
                                        fluid_inside)
        self.radius = params.radius
        self.band_widths = self.boundary_set.band_widths_array(
            [i.band_width for i in self.interfaces], self.radius)
        self.packing = packing or BAND_PACKING
        self.tangential_shifting = bool(tangential_shifting)
        self.dx = params.dx
        self.particle_mass = params.rho0 * params.dx * params.dx
        origin = lattice_origin if lattice_origin is not None else (0.5 * params.dx, 0.5 * params.dx)
        self.seed_points = [
            self.boundary_set.seed_lattice(k, self.band_widths[k], params.dx, origin,
                                           interface.seed_region)
            for k, interface in enumerate(self.interfaces)
        ]
        self._classify_at_start(model)
        self.set_external_values(model, model.time)
        model.add_boundary(self)

    # -- set-up ---------------------------------------------------------------------------
    def _classify_at_start(self, model) -> None:
        pa = model.particles
        candidates = np.flatnonzero(pa.kind != ParticleKind.WALL)
        result = self.boundary_set.classify(pa.x[candidates], pa.y[candidates],
                                            self.band_widths, self.radius)
        kind = pa.kind.copy()
        owner = pa.owner.copy()
        kind[candidates] = result.kind
        owner[candidates] = np.where(result.kind == FLUID, -1, result.owner)
        deleted = np.zeros(pa.n, bool)
        deleted[candidates] = result.kind == DELETED
        pa.kind[:] = kind
        pa.owner[:] = owner
        if deleted.any():
            pa.remove(deleted)
        counts = self.ghost_counts(model)
        for k, count in enumerate(counts):
            if count == 0:
                raise ValueError(f"interface {k} ({self.interfaces[k].name or 'unnamed'}) has no ghost "
                                 "particle after classification: the particles do not cover its band")
        self.records = [BandRecord(int(c)) for c in counts]
        if not np.any(pa.kind == ParticleKind.FLUID):
            raise ValueError("no fluid particle is on the fluid side of the interfaces; "
                             "check the orientation (fluid on the right of each boundary)")

    def ghost_counts(self, model) -> np.ndarray:
        pa = model.particles
        ghost = pa.kind == ParticleKind.GHOST
        return np.bincount(pa.owner[ghost], minlength=len(self.interfaces))

    def shift_normals(self, model) -> tuple[np.ndarray, np.ndarray] | None:
        """With ``tangential_shifting``: the FLUID particles within a kernel radius of an
        interface whose velocity runs along it (its normal part at most its tangential part)
        and that interface's normal, along which their shift is dropped; None otherwise. The
        particle concentration across an interface is the bands' fill, and where the flow
        does not carry the particles across, the shift alone would move them into the band;
        where it does, the shift keeps regularising the arriving particles. See
        docs/decisions.md, "Shifting along the interfaces"."""
        if not self.tangential_shifting:
            return None
        pa = model.particles
        fluid = np.flatnonzero(pa.kind == ParticleKind.FLUID)
        near = np.zeros(pa.n, bool)
        normal = np.zeros((pa.n, 2))
        if fluid.size:
            phi, seg_normal = self.boundary_set.closest_normal(pa.x[fluid], pa.y[fluid])
            u, v = pa.u[fluid], pa.v[fluid]
            normal_speed = np.abs(u * seg_normal[:, 0] + v * seg_normal[:, 1])
            tangential_speed = np.abs(u * seg_normal[:, 1] - v * seg_normal[:, 0])
            close = (np.abs(phi) < self.radius) & (normal_speed <= tangential_speed)
            near[fluid[close]] = True
            normal[fluid[close]] = seg_normal[close]
        return near, normal

    # -- every RK stage ----------------------------------------------------------------
    def set_external_values(self, model, t: float, only: np.ndarray | None = None) -> None:
        """p, u, v from the external solutions and rho from the state equation on ghosts."""
        pa = model.particles
        params = model.params
        ghost = np.flatnonzero(pa.kind == ParticleKind.GHOST) if only is None else only
        if ghost.size == 0:
            return
        owner = pa.owner[ghost]
        for k, interface in enumerate(self.interfaces):
            index = ghost[owner == k]
            if index.size == 0:
                continue
            sample = interface.source.sample(pa.x[index], pa.y[index], t)
            pa.p[index] = sample.p
            pa.u[index] = sample.u
            pa.v[index] = sample.v
        if self.inflow_pressure is not None:
            self._extrapolate_inflow_pressure(model, ghost)
        pa.rho[ghost] = params.rho0 + pa.p[ghost] / (params.c0 * params.c0)

    def _extrapolate_inflow_pressure(self, model, ghost: np.ndarray) -> None:
        """Where the external velocity enters the fluid, the ghosts' pressure from the
        fluid's (:mod:`hybrid.coupling.inflow_pressure`); elsewhere the external one."""
        pa = model.particles
        phi, normal = self.boundary_set.closest_normal(pa.x[ghost], pa.y[ghost])
        weight = inflow_weight(normal[:, 0], normal[:, 1], pa.u[ghost], pa.v[ghost],
                               INFLOW_RAMP * model.params.velocity_scale)
        entering = np.flatnonzero(weight > 0.0)
        if entering.size == 0:
            return
        index = ghost[entering]
        x, y = pa.x[index], pa.y[index]
        shift = -2.0 * phi[entering]
        p_fluid = self.inflow_pressure(model, x, y, x + shift * normal[entering, 0], y + shift * normal[entering, 1])
        # a mirror without a fluid donor (a band's corner beyond the fluid) keeps the external value
        w = np.where(np.isfinite(p_fluid), weight[entering], 0.0)
        pa.p[index] = (1.0 - w) * pa.p[index] + w * np.nan_to_num(p_fluid)
        self.extrapolated_ghosts += int(np.count_nonzero(w))

    def prepare_stage(self, model, t: float) -> None:
        with model.timers.stage("interface_values"):
            self.set_external_values(model, t)

    # -- every step -------------------------------------------------------------------------
    def end_step(self, model) -> None:
        with model.timers.stage("interface_bookkeeping"):
            self._crossings(model)
            counts = self.ghost_counts(model)
            for k, record in enumerate(self.records):
                record.count_before(int(counts[k]))
            # only a lack of ghosts is corrected (paper III-A): an excess drains by itself
            # through the removal beyond S_k, and packing an over-full band only delays that
            to_correct = [
                k for k, interface in enumerate(self.interfaces)
                if interface.manage_filling
                and self.records[k].initial_count - counts[k]
                > interface.fill_threshold * self.records[k].initial_count
            ]
            for k in to_correct:
                self._seed(model, k, self.records[k].initial_count - int(counts[k]))
        for k in to_correct:
            with model.timers.stage("packing"):
                self._pack(model, k)
            self.records[k].corrections += 1
        with model.timers.stage("interface_bookkeeping"):
            if to_correct:
                moved = np.flatnonzero((model.particles.kind == ParticleKind.GHOST)
                                       & np.isin(model.particles.owner, to_correct))
                self.set_external_values(model, model.time, only=moved)
            counts = self.ghost_counts(model)
            for k, record in enumerate(self.records):
                record.count_after(int(counts[k]))

    def _crossings(self, model) -> None:
        pa = model.particles
        mobile = np.flatnonzero((pa.kind == ParticleKind.FLUID) | (pa.kind == ParticleKind.GHOST))
        result = self.boundary_set.classify(pa.x[mobile], pa.y[mobile], self.band_widths, self.radius)
        was_ghost = pa.kind[mobile] == ParticleKind.GHOST
        now_fluid = result.kind == FLUID
        to_fluid = mobile[was_ghost & now_fluid]
        to_ghost = mobile[~was_ghost & ~now_fluid]
        n_interfaces = len(self.interfaces)
        left_band = np.bincount(pa.owner[to_fluid], minlength=n_interfaces)
        pa.kind[to_fluid] = ParticleKind.FLUID
        pa.owner[to_fluid] = -1
        pa.kind[to_ghost] = ParticleKind.GHOST
        # a ghost may also pass from one band to a neighbouring one near a corner
        pa.owner[mobile[~now_fluid]] = result.owner[~now_fluid]
        entered_band = np.bincount(pa.owner[to_ghost], minlength=n_interfaces)
        if to_ghost.size:
            # a fluid particle entering a band carries the external solution from now on
            self.set_external_values(model, model.time, only=to_ghost)
        manage = np.array([i.manage_filling for i in self.interfaces])
        beyond = ~now_fluid & (np.abs(result.phi) >= self.band_widths[result.owner]) & manage[result.owner]
        removed = np.bincount(result.owner[beyond], minlength=n_interfaces)
        for k, record in enumerate(self.records):
            record.to_fluid += int(left_band[k])
            record.to_ghost += int(entered_band[k])
            record.removed += int(removed[k])
        if beyond.any():
            mask = np.zeros(pa.n, bool)
            mask[mobile[beyond]] = True
            pa.remove(mask)

    def _seed(self, model, k: int, missing: int) -> None:
        pa = model.particles
        params = model.params
        seed_x, seed_y = self.seed_points[k]
        # every particle counts towards the number density, frozen ones included: they
        # mark the far edge of the band as full
        cells = CellList.build(pa.x, pa.y, self.radius, params.box)
        sums = cells.kernel_sum(seed_x, seed_y, pa.m / pa.rho, params.h, params.kernel_id)
        chosen = select_emptiest(sums, min(missing, seed_x.size))
        pa.add(x=seed_x[chosen], y=seed_y[chosen], u=np.zeros(chosen.size), v=np.zeros(chosen.size),
               rho=np.full(chosen.size, params.rho0), p=np.zeros(chosen.size),
               m=np.full(chosen.size, self.particle_mass),
               kind=np.full(chosen.size, int(ParticleKind.GHOST), np.int8),
               owner=np.full(chosen.size, k, np.int16))
        self.records[k].seeded += int(chosen.size)

    def _pack(self, model, k: int) -> None:
        pa = model.particles
        params = model.params
        # only particles within reach of band k take part: the band, R behind and R in front
        phi = self.boundary_set.signed_distances(pa.x, pa.y)[:, k]
        near = np.flatnonzero((phi > -(self.band_widths[k] + 2 * self.radius)) & (phi < 2 * self.radius))
        movable = (pa.kind[near] == ParticleKind.GHOST) & (pa.owner[near] == k)
        x = pa.x[near].copy()
        y = pa.y[near].copy()
        report = pack_particles(x, y, movable, params.dx, params.h, params.kernel, params.box,
                                self.packing)
        moved = near[movable]
        # a ghost that packing would push onto the fluid side stays where it was: held
        # fluid particles repel, but a band edge with few fluid neighbours may not; nor
        # past the band's far side, where it would be removed and seeded again at once
        # (where the domain's outline cuts off the frozen layer that holds that side,
        # docs/decisions.md, "A packed ghost stays inside its band")
        phi_after = self.boundary_set.signed_distances(x[movable], y[movable])[:, k]
        crossed = (phi_after > 0) | (phi_after <= -self.band_widths[k])
        x[np.flatnonzero(movable)[crossed]] = pa.x[moved[crossed]]
        y[np.flatnonzero(movable)[crossed]] = pa.y[moved[crossed]]
        region = self.interfaces[k].seed_region
        if region is not None:
            # the seed region bounds the band (e.g. a channel's walls): packing may not push
            # a ghost out of it, where the external solution may not even be defined
            np.clip(x, region[0], region[1], out=x)
            np.clip(y, region[2], region[3], out=y)
        pa.x[moved] = x[movable]
        pa.y[moved] = y[movable]
        self.records[k].packing_iterations += report.iterations

    # -- restart ------------------------------------------------------------------------
    _TOTALS = ("seeded", "removed", "to_fluid", "to_ghost", "corrections", "packing_iterations",
               "largest_lack_before", "largest_excess", "largest_lack_after")

    def state_arrays(self) -> dict[str, np.ndarray]:
        """The bookkeeping a restart needs for :meth:`summary` to go on as if uninterrupted:
        N0_k and the running totals and extremes, one entry per interface."""
        arrays = {"initial_count": np.array([r.initial_count for r in self.records], np.int64)}
        for name in self._TOTALS:
            arrays[name] = np.array([getattr(r, name) for r in self.records], np.int64)
        return arrays

    def load_state(self, arrays: dict[str, np.ndarray]) -> None:
        """Restore :meth:`state_arrays`; N0_k must be this set-up's (the same case). The
        per-step counts start again empty."""
        k = len(self.interfaces)
        missing = {"initial_count", *self._TOTALS} - set(arrays)
        if missing:
            raise ValueError(f"load_state: band arrays lack {sorted(missing)}")
        initial = np.asarray(arrays["initial_count"]).ravel()
        mine = np.array([r.initial_count for r in self.records])
        if initial.shape != (k,) or not np.array_equal(initial, mine):
            raise ValueError(f"load_state: the saved bands start with {initial.tolist()} ghosts, this "
                             f"set-up with {mine.tolist()}: not the same interfaces")
        for name in self._TOTALS:
            if np.asarray(arrays[name]).shape != (k,):
                raise ValueError(f"load_state: band array {name} has shape "
                                 f"{np.asarray(arrays[name]).shape}, expected ({k},)")
        for j, record in enumerate(self.records):
            for name in self._TOTALS:
                setattr(record, name, int(np.asarray(arrays[name])[j]))
            record.counts_before = []
            record.counts_after = []

    # -- reporting ------------------------------------------------------------------------
    def summary(self) -> list[dict]:
        out = []
        for k, (interface, record) in enumerate(zip(self.interfaces, self.records)):
            out.append({
                "interface": k,
                "name": interface.name,
                "initial_ghosts": record.initial_count,
                "max_relative_lack_after_correction": record.largest_lack_after / record.initial_count,
                "max_relative_excess": record.largest_excess / record.initial_count,
                "max_relative_lack_before_correction": record.largest_lack_before / record.initial_count,
                "seeded": record.seeded,
                "to_fluid": record.to_fluid,
                "to_ghost": record.to_ghost,
                "removed": record.removed,
                "corrections": record.corrections,
                "packing_iterations": record.packing_iterations,
            })
        return out
