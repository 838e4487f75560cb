"""SPH coupled both ways with the finite-volume solver (paper section VI-B, method.md 4).

The FV layout covers the bulk; the SPH domain covers the part with the free surface; they
overlap. The SPH domain's interface band lies inside the FV region and takes p, u, v from
the FV field by bilinear interpolation (grid to particle); the FV layout's external fringe
cells lie inside the SPH fluid and take p, u, v from the SPH particles by first-order MLS
(particle to cell), after which the FV layout corrects the fringe fluxes so that its
Poisson problem stays compatible. Pressures are total pressures on both sides (gravity as
a body force, the hydrostatic part included); each side sees the other's pressure mapped
to its own equation of state (:mod:`hybrid.coupling.pressure`, ``match_pressure``), so a
column at rest is at rest on both sides of the overlap.

Order of operations in one coupled step [t^n, t^{n+1}], dt = dt_FV (``time_coupling``):

``"extrapolated"`` (the default):

1. **SPH sub-cycles** from t^n to t^{n+1} in k = ceil(dt / dt_SPH) equal steps. At every
   RK4 stage its ghosts take u, v from the FV field extrapolated linearly in time from its
   states at t^{n-1} and t^n (:meth:`FVLayout.sample`; the first step holds the initial
   state) and move with that velocity; their pressure is the FV's at t^n, held through
   the step. Extrapolating the pressure as well raises the gain of the loop described
   below (see docs/decisions.md, "The SPH-FV time coupling extrapolates the FV velocity").
2. **Capture** the SPH state at t^{n+1}.
3. **FV step** from t^n to t^{n+1} with its fringe at the SPH state at t^{n+1}, as the
   paper's scheme has it.

``"predictor-corrector"`` (the scheme before it, kept for comparison): an FV predictor step
with the fringe held at the SPH state of t^n, the SPH sub-cycles against the predicted field
interpolated between t^n and t^{n+1}, then the FV step is taken again from t^n with the
fringe at t^{n+1} (``"lagged"``: without that corrector step). Why it is not the default:
holding the fringe velocity makes the predicted fringe acceleration zero, and the pressure
of an incompressible solver is the answer to that acceleration, so the ghosts' wave
pressure swings from its value at t^n to about -1.25 times it at t^{n+1}: on average they
carry almost none of it. That error damps the wave and, by luck, also a coupling
instability (below); the figures: docs/decisions.md, "The SPH-FV time coupling
extrapolates the FV velocity". The extrapolated scheme gives the ghosts the FV velocity to second
order in time and the FV pressure of t^n (half an FV step behind on average), and takes one
FV step per coupled step instead of two.

The loop that can go unstable: the FV pressure in the band answers the acceleration of
the fringe velocity, the ghosts hand it to the SPH next to the band, and the SPH's answer
reaches the fringe again through the MLS sample (the explicit exchange between an
incompressible and a compressible solver behaves like the added-mass effect of
partitioned fluid-structure coupling: it does not go away with a shorter step). Its gain
falls with the distance d between the SPH interface and the FV fringe (for the wave's mode
as a potential field decays, roughly exp(-k d)); the layout keeps that overlap at least
``MIN_OVERLAP_WAVELENGTHS`` wavelengths (:mod:`hybrid.cases.standing_wave_fv`; see
docs/decisions.md, "The SPH interface and the FV fringe are at least 0.13 wavelengths
apart").

The FV time step is limited by its convective CFL only (capped by ``max_dt``), so one FV
step spans many SPH steps at fine SPH resolution.
"""
from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from hybrid.coupling.pressure import AsIncompressible, AsWeaklyCompressible
from hybrid.protocol import GridOutput, ParticleOutput
from hybrid.coupling.sph_domain import SPHDomainSolution
from hybrid.sph.particles import ParticleKind
from hybrid.timing import StageTimers

TIME_COUPLINGS = ("extrapolated", "predictor-corrector", "lagged")


class _GhostView:
    """The FV field as the ghosts see it in the extrapolated scheme: u, v at t (extrapolated
    ahead of the FV time), p at the FV's current time at the latest."""

    def __init__(self, fv) -> None:
        self.fv = fv

    def sample(self, x: np.ndarray, y: np.ndarray, t: float):
        return self.fv.sample(x, y, t, pressure_time=min(float(t), self.fv.time))


class CoupledSPHFV:
    """One SPH domain and one FV layout advanced together (see the module docstring).

    ``sph_bands`` are the SPH domain's interface bands; ``interfaces`` selects which of
    them the FV field feeds (default all). ``fringe_block`` / ``fringe_region`` mark the FV
    cells fed by the SPH (see :meth:`FVLayout.set_external_fringe`). ``split_level`` is the
    height below which the FV layout, and above which the SPH domain, counts in the
    combined kinetic energy and enstrophy (the SPH interface line). ``fv_velocity(x, y)``
    and ``fv_pressure(x, y)`` give the FV initial state (see :meth:`FVLayout.set_initial`).
    ``time_coupling`` is one of :data:`TIME_COUPLINGS` (see the module docstring).
    """

    def __init__(self, sph, sph_bands, fv, fringe_block: int | str, fringe_region: Any,
                 split_level: float, interfaces: Sequence[int] | None = None,
                 fv_velocity: Any = None, fv_pressure: Any = None,
                 time_coupling: str = "extrapolated", match_pressure: bool = True) -> None:
        if sph_bands is None:
            raise ValueError("sph_bands: the SPH domain needs an interface band fed by the FV layout")
        if not math.isfinite(split_level):
            raise ValueError(f"split_level={split_level} must be finite")
        if time_coupling not in TIME_COUPLINGS:
            raise ValueError(f"time_coupling={time_coupling!r} must be one of {TIME_COUPLINGS}")
        self.sph = sph
        self.sph_bands = sph_bands
        self.fv = fv
        self.split_level = float(split_level)
        self.time_coupling = time_coupling
        self.timers = StageTimers()
        self.step_count = 0
        self.sph_substeps = 0
        indices = range(len(sph_bands.interfaces)) if interfaces is None else interfaces
        ghost_view = _GhostView(fv) if time_coupling == "extrapolated" else fv
        for k in indices:
            if not 0 <= k < len(sph_bands.interfaces):
                raise ValueError(f"interfaces: index {k} is not in [0, {len(sph_bands.interfaces) - 1}]")
            sph_bands.interfaces[k].source = (AsWeaklyCompressible(ghost_view, sph.params.rho0, sph.params.c0)
                                              if match_pressure else ghost_view)
        self.match_pressure = bool(match_pressure)
        self.fringe_source = SPHDomainSolution(sph, capture_now=True)
        fringe_view = (AsIncompressible(self.fringe_source, sph.params.rho0, sph.params.c0)
                       if match_pressure else self.fringe_source)
        fv.set_external_fringe(fringe_block, fringe_region, fringe_view)
        # the fringe must be known before the layout is built by its initial state
        fv.set_initial(fv_velocity, fv_pressure, time=sph.time)
        if abs(fv.time - sph.time) > 1e-12:
            raise ValueError(f"the FV layout (t={fv.time}) and the SPH domain (t={sph.time}) "
                             "must start at the same time")
        # the ghosts carry the FV field from the start
        sph_bands.set_external_values(sph, sph.time)

    @property
    def time(self) -> float:
        return self.fv.time

    # -- stepping -------------------------------------------------------------------------
    def stable_dt(self) -> float:
        """The FV step, shortened to a whole number of stable SPH steps (at least one): the
        SPH then sub-cycles at its own stable step instead of ``ceil`` rounding every FV step
        up to one more, shorter SPH step."""
        dt_fv = self.fv.stable_dt()
        dt_sph = self.sph.stable_dt()
        whole = math.floor(dt_fv / dt_sph * (1.0 + 1e-9))
        return dt_fv if whole < 1 else whole * dt_sph

    def substeps_for(self, dt: float) -> int:
        return max(1, int(math.ceil(dt / self.sph.stable_dt() * (1.0 - 1e-12))))

    def step(self, dt: float) -> None:
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt={dt} must be a finite number > 0")
        t_old, fv_steps = self.fv.time, self.fv.step_count
        t_new = t_old + dt
        saved = None
        if self.time_coupling != "extrapolated":
            with self.timers.stage("fv"):
                if self.time_coupling == "predictor-corrector":
                    saved = {k: v.copy() for k, v in self.fv.state_arrays().items()}
                self.fv.step(dt)
        substeps = self.substeps_for(dt)
        with self.timers.stage("sph"):
            for i in range(substeps):
                # land exactly on the FV time
                remaining = t_new - self.sph.time
                self.sph.step(remaining / (substeps - i))
        self.sph.time = t_new
        with self.timers.stage("exchange"):
            self.fringe_source.capture()
        if self.time_coupling != "lagged":
            with self.timers.stage("fv"):
                if saved is not None:
                    self.fv.load_state(saved, t_old, fv_steps)
                self.fv.step(dt)
        self.sph_substeps += substeps
        self.step_count += 1

    # -- diagnostics ----------------------------------------------------------------------
    def _fv_below_split(self) -> tuple[float, float]:
        """FV kinetic energy and enstrophy of the cells below the split level."""
        energy = 0.0
        enstrophy = 0.0
        rho0 = self.fv.rho0
        for name, record in self.fv.output_fields().items():
            yc = record.y_centres
            dy = float(yc[1] - yc[0])
            dx = float(record.x_centres[1] - record.x_centres[0])
            # share of each cell row below the split level
            weight = np.clip((self.split_level - (yc - 0.5 * dy)) / dy, 0.0, 1.0)[:, None]
            # active cells not under a finer block (not fringe, not external, not twice)
            counted = self.fv.counted_cells(name)
            u, v, w = record.fields["u"], record.fields["v"], record.fields["vorticity"]
            energy += 0.5 * rho0 * float(np.sum(np.where(counted, weight * (u * u + v * v), 0.0))) * dx * dy
            enstrophy += float(np.nansum(np.where(counted, weight * w * w, 0.0))) * dx * dy
        return energy, enstrophy

    def _sph_above_split(self) -> tuple[float, float]:
        pa = self.sph.particles
        fluid = (pa.kind == ParticleKind.FLUID) & (pa.y >= self.split_level)
        omega = self.sph.vorticity()[fluid]
        energy = 0.5 * float(np.sum(pa.m[fluid] * (pa.u[fluid] ** 2 + pa.v[fluid] ** 2)))
        enstrophy = float(np.sum(pa.m[fluid] / pa.rho[fluid] * omega * omega))
        return energy, enstrophy

    def diagnostics(self) -> dict[str, float]:
        fv_energy, fv_enstrophy = self._fv_below_split()
        sph_energy, sph_enstrophy = self._sph_above_split()
        out = {"time": self.time, "kinetic_energy": fv_energy + sph_energy,
               "enstrophy": fv_enstrophy + sph_enstrophy,
               "kinetic_energy_fv": fv_energy, "kinetic_energy_sph": sph_energy,
               "enstrophy_fv": fv_enstrophy, "enstrophy_sph": sph_enstrophy,
               "sph_substeps": float(self.sph_substeps)}
        sph = self.sph.diagnostics()
        out["max_speed"] = sph["max_speed"]
        out["mass_sph"] = sph["mass"]
        return out

    def stage_seconds(self) -> dict[str, float]:
        """Wall time by part: FV step, SPH steps, and the exchange between them (sampling
        the FV field on the ghosts, capturing and MLS-sampling the SPH field on the fringe)."""
        sph_t = self.sph.timers.seconds
        fv_t = self.fv.timers.seconds
        exchange = (self.timers.seconds.get("exchange", 0.0) + sph_t.get("interface_values", 0.0)
                    + fv_t.get("external", 0.0))
        return {"fv": self.timers.seconds.get("fv", 0.0), "sph": self.timers.seconds.get("sph", 0.0),
                "exchange": exchange}

    def all_timers(self) -> StageTimers:
        """The coupling's own stages with the SPH's and the FV's inside them (prefixed
        ``sph.`` and ``fv.``; those are parts of the coupling's ``sph`` and ``fv``)."""
        merged = StageTimers()
        merged.merge(self.timers)
        merged.merge(self.sph.timers, prefix="sph.")
        merged.merge(self.fv.timers, prefix="fv.")
        return merged

    # -- state ----------------------------------------------------------------------------
    def state_arrays(self) -> dict[str, np.ndarray]:
        arrays = {"sph." + k: v for k, v in self.sph.state_arrays().items()}
        arrays.update({"fv." + k: v for k, v in self.fv.state_arrays().items()})
        arrays.update({"coupling." + k: v for k, v in self.fringe_source.export_levels().items()})
        arrays["coupling.counters"] = np.array([self.sph_substeps, self.sph.step_count,
                                                self.fv.step_count], dtype=np.int64)
        arrays["coupling.sph_time"] = np.array([self.sph.time])
        return arrays

    def load_state(self, arrays: dict[str, np.ndarray], time: float, step_count: int) -> None:
        counters = arrays["coupling.counters"]
        self.sph.load_state({k[4:]: v for k, v in arrays.items() if k.startswith("sph.")},
                            float(arrays["coupling.sph_time"][0]), int(counters[1]))
        self.fv.load_state({k[3:]: v for k, v in arrays.items() if k.startswith("fv.")},
                           time, int(counters[2]))
        self.fringe_source.import_levels({k[len("coupling."):]: v for k, v in arrays.items()
                                          if k.startswith("coupling.level")})
        self.sph_substeps = int(counters[0])
        self.step_count = int(step_count)

    def parameters(self) -> dict[str, Any]:
        return {"model": "sph-fv", "split_level": self.split_level, "time_coupling": self.time_coupling,
                "match_pressure": self.match_pressure,
                "sph": self.sph.parameters(), "fv": self.fv.parameters()}

    def output_fields(self) -> dict[str, ParticleOutput | GridOutput]:
        out = dict(self.sph.output_fields())
        out.update({"fv_" + name: record for name, record in self.fv.output_fields().items()})
        return out
