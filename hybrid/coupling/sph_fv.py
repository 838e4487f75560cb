"""SPH coupled both ways with the finite-volume solver (paper section VI-B, method.md 4).

The FV layout covers the bulk; the SPH domain covers the part with the free surface; they
overlap. The SPH domain's interface band lies inside the FV region and takes p, u, v from
the FV field by bilinear interpolation (grid to particle; biquadratic where flow crosses
the interface, ``ghost_order``); the FV layout's external fringe
cells lie inside the SPH fluid and take p, u, v from the SPH particles by MLS of order
``mls_order`` (particle to cell), after which the FV layout corrects the fringe fluxes so that its
Poisson problem stays compatible. Pressures are total pressures on both sides (gravity as
a body force, the hydrostatic part included); each side sees the other's pressure mapped
to its own equation of state (:mod:`hybrid.coupling.pressure`, ``match_pressure``), so a
column at rest is at rest on both sides of the overlap.

Order of operations in one coupled step [t^n, t^{n+1}], dt = dt_FV (``time_coupling``).
The default follows the flux the SPH bands declare (``Interface.manage_filling``): a
periodic flux (the standing wave) takes ``"extrapolated"`` with one exchange per step, a
flux through the interface ``"step-pressure"`` iterated within the step
(``coupling_iterations``); see docs/decisions.md, "SPH-FV time coupling".

``"extrapolated"``:

1. **SPH sub-cycles** from t^n to t^{n+1} in k = ceil(dt / dt_SPH) equal steps, its ghosts
   moving with the FV velocity extrapolated linearly from t^{n-1}, t^n (the first step holds
   the initial state), their pressure the FV's at t^n, held: extrapolated too, it raises the
   gain of the loop below (docs/decisions.md, "The SPH-FV time coupling extrapolates the
   FV velocity where the flux is periodic").
2. **Capture** the SPH state at t^{n+1}.
3. **FV step** from t^n to t^{n+1} with its fringe at the SPH state at t^{n+1}, as the
   paper's scheme has it.

``"step-pressure"``: as ``"extrapolated"``, but the ghosts' pressure is the one of the FV
step the SPH sub-cycles lie in, the half-step pressure that accelerates the FV field over
that step (:meth:`FVLayout.sample` with ``step_pressure``), not the FV pressure
extrapolated to an integer time level. With ``coupling_iterations`` > 1 the exchange is
repeated from t^n (the SPH against the FV iterate at t^{n+1}, interpolated in time, then
the FV step against the new SPH state) and relaxed by Aitken's rule until the FV iterate
settles (:meth:`CoupledSPHFV._iterated_step`; its residual's size ``coupling_norm``, one of
:data:`~hybrid.coupling.iterated_exchange.COUPLING_NORMS`): the two solvers then share the pressure that
moves them both, which the flow through the interface needs (its FV region's whole
inertia answers every change of the fringe's flow rate: the added-mass loop below).

``"predictor-corrector"`` (the scheme before it, kept for comparison): an FV predictor step
with the fringe held at the SPH state of t^n, the SPH sub-cycles against the predicted field
interpolated between t^n and t^{n+1}, then the FV step is taken again from t^n with the
fringe at t^{n+1} (``"lagged"``: without that corrector step). It is not the default: the
held fringe velocity makes the predicted fringe acceleration, and so the incompressible
pressure that answers it, wrong, and the ghosts carry almost none of the wave's pressure
(docs/decisions.md, "The SPH-FV time coupling extrapolates the FV velocity where the flux
is periodic").

The loop that can go unstable: the FV pressure in the band answers the acceleration of
the fringe velocity, the ghosts hand it to the SPH next to the band, and the SPH's answer
reaches the fringe again through the MLS sample (the explicit exchange between an
incompressible and a compressible solver behaves like the added-mass effect of
partitioned fluid-structure coupling: it does not go away with a shorter step). Its gain
falls with the distance d between the SPH interface and the FV fringe (for the wave's mode
as a potential field decays, roughly exp(-k d)); the layout keeps that overlap at least
``MIN_OVERLAP_WAVELENGTHS`` wavelengths (:mod:`hybrid.cases.standing_wave_fv`; see
docs/decisions.md, "The SPH interface and the FV fringe are at least 0.13 wavelengths
apart"). With a flux through the interface the loop runs through the flow rate of the
whole FV region, its gain the ratio of the FV region's inertia to the SPH's, which no
overlap lowers: the iterated step-pressure exchange is for that loop (docs/decisions.md,
"SPH-FV time coupling"). The FV step (:meth:`CoupledSPHFV.stable_dt`) spans many SPH steps.
"""
from __future__ import annotations

import logging
import math
from typing import Any, Callable, Sequence

import numpy as np

from hybrid.fv.layout import CFL_LIMIT
from hybrid.coupling.pressure import AsIncompressible, AsWeaklyCompressible, RelativeToReference, weakly_compressible_pressure
from hybrid.protocol import GridOutput, ParticleOutput, Watched
from hybrid.coupling.iterated_exchange import (INITIAL_RELAXATION, QUASI_NEWTON_REUSE, QuasiNewton, ReadEntries,
                                               aitken_factor, check_exchange_options, exchange_vector,
                                               exchange_weights, predicted_state, residual_size,
                                               with_exchange_vector)
from hybrid.coupling.side_sums import fv_side_sums, sph_side_sums
from hybrid.coupling.sph_domain import SPHDomainSolution
from hybrid.coupling.substeps import advance_to, substeps_within
from hybrid.sph.particles import ALL_FIELDS, ParticleKind
from hybrid.timing import StageTimers

logger = logging.getLogger(__name__)

TIME_COUPLINGS = ("extrapolated", "step-pressure", "predictor-corrector", "lagged")
PRESSURE_LEVELS = ("sph", "fv")
"""Who sets the pressure level both sides share: the SPH (its free surface holds an
absolute pressure) or the FV layout's own gauge (see docs/decisions.md, "Who owns the
pressure level of an SPH-FV layout")."""
AHEAD_COUPLINGS = ("extrapolated", "step-pressure")
"""The schemes whose SPH runs ahead of the FV, against its extrapolated velocity."""

PERIODIC_FLUX_COUPLING = "extrapolated"
PERIODIC_FLUX_MLS_ORDER = 1
FLOW_THROUGH_COUPLING = "step-pressure"
FLOW_THROUGH_MLS_ORDER = 2
FLOW_THROUGH_ITERATIONS = 10
PERIODIC_FLUX_GHOST_ORDER = 1
FLOW_THROUGH_GHOST_ORDER = 2
"""The defaults by the flux the bands declare (``Interface.manage_filling``): a periodic
flux (the standing wave) takes the extrapolated scheme with a first-order fringe fit and
one exchange per step, a flux through the interface the step-pressure scheme, iterated
(at most ``FLOW_THROUGH_ITERATIONS`` passes), with a second-order fit (exact on a parabola)
and the ghosts reading the FV field by biquadratic instead of bilinear interpolation. The measurements that decided: docs/decisions.md, "SPH-FV time
coupling"."""

DEFAULT_COUPLING_TOLERANCE = 1e-3
"""The iterated exchange stops when the FV velocities, and the pressure over rho0 U, change
by less than this times U between passes, U the larger of the FV's largest speed and the
SPH's declared speed scale (``SPHParameters.velocity_scale``): a flow started from rest
has no speed of its own to measure a change against (docs/decisions.md, "The iterated
exchange measures its change against the declared speed")."""

ACOUSTIC_STEP_FACTOR = 1.5
"""The iterated exchange's FV step is at least this times the sound's travel time from the
SPH interfaces to the FV fringe (:meth:`CoupledSPHFV.acoustic_delay`), within the FV's
``CFL_LIMIT``: the SPH fringe answers a change of the ghosts' pressure only that much
later, and an answer that falls in a later step escapes the iteration and closes an
explicit loop of the FV's added mass (docs/decisions.md, "The iterated exchange's step
covers the sound's travel to the fringe")."""

class GhostView:
    """The FV field as the ghosts see it: u, v at t (extrapolated ahead of the FV time), p
    at the FV's current time at the latest (``"extrapolated"``) or the pressure of the FV's
    last step, the one that accelerated its field over that step (``"step-pressure"``);
    interpolated in space at ``order`` (1 bilinear, 2 biquadratic)."""

    def __init__(self, fv, step_pressure: bool = False, order: int = 1, read: ReadEntries | None = None) -> None:
        self.fv, self.step_pressure, self.order, self.read = fv, bool(step_pressure), int(order), read

    def sample(self, x: np.ndarray, y: np.ndarray, t: float):
        if self.read is not None:
            self.read.record(x, y)
        if self.step_pressure:
            return self.fv.sample(x, y, t, step_pressure=True, order=self.order)
        return self.fv.sample(x, y, t, pressure_time=min(float(t), self.fv.time), order=self.order)


class CoupledSPHFV:
    """One SPH domain and one FV layout advanced together (see the module docstring).

    ``sph_bands`` are the SPH domain's interface bands; ``interfaces`` selects which of them
    the FV field feeds (default all). ``fringe_block`` / ``fringe_region`` mark the FV cells
    fed by the SPH (:meth:`FVLayout.set_external_fringe`). ``sph_region(x, y) -> bool`` is
    True where the SPH, False where the FV counts in the combined energy and enstrophy;
    ``split_level`` is the shortcut for ``y >= split_level`` (given both, it sets the FV
    cells' share, exact for a horizontal split).
    ``fv_velocity(x, y)`` and ``fv_pressure(x, y)`` give the FV initial state (see
    :meth:`FVLayout.set_initial`). ``time_coupling`` is one of :data:`TIME_COUPLINGS` (see
    the module docstring). ``mls_order`` (1 or 2) is the order of the MLS fit of the SPH
    field on the FV fringe (:class:`~hybrid.coupling.sph_domain.SPHDomainSolution`).
    ``pressure_level`` (one of :data:`PRESSURE_LEVELS`; default ``"sph"`` if the SPH has a
    free surface, else ``"fv"``) says whose pressure level the other follows.
    ``ghost_order`` (1 or 2) is the order of the interpolation of the FV field on the
    ghosts (grid to particle: bilinear or biquadratic). ``coupling_*``: the iterated exchange
    (:mod:`hybrid.coupling.iterated_exchange`).
    """

    def __init__(self, sph, sph_bands, fv, fringe_block: int | str, fringe_region: Any,
                 split_level: float | None = None, interfaces: Sequence[int] | None = None,
                 fv_velocity: Any = None, fv_pressure: Any = None,
                 time_coupling: str | None = None, match_pressure: bool = True,
                 sph_region: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
                 mls_order: int | None = None, coupling_iterations: int | None = None,
                 coupling_tolerance: float = DEFAULT_COUPLING_TOLERANCE,
                 pressure_level: str | None = None, ghost_order: int | None = None,
                 relative_pressure: bool | None = None, coupling_acceleration: str = "aitken",
                 coupling_reuse: int = QUASI_NEWTON_REUSE, coupling_norm: str = "max") -> None:
        if sph_bands is None:
            raise ValueError("sph_bands: the SPH domain needs an interface band fed by the FV layout")
        # flux through a band (it seeds and removes ghosts) or a periodic one: the scheme
        # follows (docs/decisions.md, "SPH-FV time coupling")
        fed = range(len(sph_bands.interfaces)) if interfaces is None else interfaces
        self.flow_through = any(sph_bands.interfaces[k].manage_filling for k in fed
                                if 0 <= k < len(sph_bands.interfaces))
        if time_coupling is None:
            time_coupling = FLOW_THROUGH_COUPLING if self.flow_through else PERIODIC_FLUX_COUPLING
        if mls_order is None:
            mls_order = FLOW_THROUGH_MLS_ORDER if self.flow_through else PERIODIC_FLUX_MLS_ORDER
        if coupling_iterations is None:
            coupling_iterations = FLOW_THROUGH_ITERATIONS if self.flow_through else 1
        if ghost_order is None:
            ghost_order = FLOW_THROUGH_GHOST_ORDER if self.flow_through else PERIODIC_FLUX_GHOST_ORDER
        if ghost_order not in (1, 2):
            raise ValueError(f"ghost_order={ghost_order!r} must be 1 (bilinear) or 2 (biquadratic)")
        self.ghost_order = int(ghost_order)
        if pressure_level is None:
            pressure_level = "sph" if sph.params.free_surface else "fv"
        if pressure_level not in PRESSURE_LEVELS:
            raise ValueError(f"pressure_level={pressure_level!r} must be one of {PRESSURE_LEVELS}")
        self.pressure_level = pressure_level
        if relative_pressure is None:
            # a level set by an outflow may lie far from the gauge the SPH starts at
            relative_pressure = pressure_level == "fv" and any(
                block.bc[side].kind == "outflow" for block in fv.blocks for side in block.bc)
        if relative_pressure and pressure_level != "fv":
            raise ValueError("relative_pressure=True needs pressure_level='fv': where the SPH sets "
                             "the level (its free surface) the FV must see it")
        self.relative_pressure = bool(relative_pressure)
        if split_level is None and sph_region is None:
            raise ValueError("give split_level (the SPH above a level) or sph_region "
                             "(a callable (x, y) -> bool, True on the SPH side)")
        if split_level is not None and not math.isfinite(split_level):
            raise ValueError(f"split_level={split_level} must be finite")
        if sph_region is not None and not callable(sph_region):
            raise ValueError(f"sph_region={sph_region!r} must be a callable (x, y) -> bool array")
        if time_coupling not in TIME_COUPLINGS:
            raise ValueError(f"time_coupling={time_coupling!r} must be one of {TIME_COUPLINGS}")
        if mls_order not in (1, 2):
            raise ValueError(f"mls_order={mls_order!r} must be 1 or 2")
        check_exchange_options(coupling_iterations, coupling_tolerance, coupling_acceleration, coupling_reuse,
                               coupling_norm)
        # the entries the ghosts read, for a residual over them alone
        self.read = ReadEntries(fv.blocks) if coupling_norm == "rms" and coupling_iterations > 1 else None
        self.acceleration, self.reuse, self.norm = coupling_acceleration, int(coupling_reuse), coupling_norm
        self.quasi_newton = QuasiNewton(self.reuse) if coupling_acceleration == "iqn-ils" else None
        self.iterations = int(coupling_iterations)
        self.coupling_tolerance = float(coupling_tolerance)
        self.relaxation = INITIAL_RELAXATION
        self.last_iterations = 1
        self.iterations_total = 0
        self.sph = sph
        self.sph_bands = sph_bands
        self.fv = fv
        self.split_level = None if split_level is None else float(split_level)
        if sph_region is None:
            level = self.split_level

            def sph_region(x: np.ndarray, y: np.ndarray) -> np.ndarray:
                return np.asarray(y) >= level
        self.sph_region = sph_region
        self.time_coupling = time_coupling
        self.mls_order = int(mls_order)
        self.timers = StageTimers()
        self.step_count = 0
        self.sph_substeps = 0
        indices = range(len(sph_bands.interfaces)) if interfaces is None else interfaces
        ghost_view = GhostView(fv, step_pressure=time_coupling == "step-pressure", order=self.ghost_order,
                                read=self.read) \
            if time_coupling in AHEAD_COUPLINGS or self.ghost_order != 1 or self.read else fv
        for k in indices:
            if not 0 <= k < len(sph_bands.interfaces):
                raise ValueError(f"interfaces: index {k} is not in [0, {len(sph_bands.interfaces) - 1}]")
        self.pressure_reference = None
        if self.relative_pressure:
            # one level for all fed bands, from fixed points inside them (the FV side)
            seeds = [sph_bands.seed_points[k] for k in indices]
            ghost_view = self.pressure_reference = RelativeToReference(
                ghost_view, np.concatenate([s[0] for s in seeds]), np.concatenate([s[1] for s in seeds]))
        for k in indices:
            sph_bands.interfaces[k].source = (AsWeaklyCompressible(ghost_view, sph.params.rho0, sph.params.c0)
                                              if match_pressure else ghost_view)
        self.match_pressure = bool(match_pressure)
        self.fringe_source = SPHDomainSolution(sph, capture_now=True, mls_order=self.mls_order)
        fringe_view = (AsIncompressible(self.fringe_source, sph.params.rho0, sph.params.c0)
                       if match_pressure else self.fringe_source)
        fv.set_external_fringe(fringe_block, fringe_region, fringe_view,
                               follow_level=pressure_level == "sph")
        # the fringe must be known before the layout is built by its initial state
        fv.set_initial(fv_velocity, fv_pressure, time=sph.time)
        if abs(fv.time - sph.time) > 1e-12:
            raise ValueError(f"the FV layout (t={fv.time}) and the SPH domain (t={sph.time}) "
                             "must start at the same time")
        # the ghosts carry the FV field from the start
        sph_bands.set_external_values(sph, sph.time)
        self.acoustic_delay = self._acoustic_delay(indices)
        self._short_step_warned = False

    @property
    def time(self) -> float:
        return self.fv.time

    # -- stepping -------------------------------------------------------------------------
    def stable_dt(self) -> float:
        """The FV step (:meth:`_fv_step`: within the FV's extrapolation horizon, lengthened
        for the iterated exchange to cover the acoustic delay), rounded down to a whole number
        of stable SPH steps (at least one): the SPH sub-cycles at its own stable step instead
        of ``ceil`` rounding every FV step up to one more, shorter SPH step."""
        dt_fv = self._fv_step()
        dt_sph = self.sph.stable_dt()
        whole = math.floor(dt_fv / dt_sph * (1.0 + 1e-9))
        return dt_fv if whole < 1 else whole * dt_sph

    def _acoustic_delay(self, interfaces: Sequence[int]) -> float:
        """The time sound takes from the SPH interfaces fed by the FV to the farthest face of
        the FV fringe's rim, ``max_f min_k |phi_k(f)| / c0``: how long a change of the
        ghosts' pressure takes to reach the SPH field the FV reads."""
        x, y = self.fv.external_face_points()
        fed = list(interfaces)
        if x.size == 0 or not fed:
            return 0.0
        distance = np.abs(self.sph_bands.boundary_set.signed_distances(x, y)[:, fed]).min(axis=1)
        return float(distance.max()) / float(self.sph.params.c0)

    def _fv_step(self) -> float:
        """The FV step before the SPH's rounding: its CFL step within the extrapolation
        limit, lengthened for the iterated exchange to ``ACOUSTIC_STEP_FACTOR`` times the
        acoustic delay as far as the FV's ``CFL_LIMIT`` allows (a warning once if even that
        step is shorter than the delay itself)."""
        dt_fv = min(self.fv.stable_dt(), self._extrapolation_limit())
        least = ACOUSTIC_STEP_FACTOR * self.acoustic_delay
        if self.iterations > 1 and dt_fv < least:
            longest = min(self.fv.stable_dt(cfl=CFL_LIMIT), self._extrapolation_limit())
            if longest < self.acoustic_delay and not self._short_step_warned:
                self._short_step_warned = True
                logger.warning("t=%.4g: the FV step %.3g (at CFL %g) is shorter than the sound's travel "
                               "from the SPH interfaces to the FV fringe (%.3g): the iterated exchange may "
                               "not hold its loop (raise c0, shorten the overlap, or give an outflow that sets "
                               "it a sponge); the step is set by %s", self.time, longest, CFL_LIMIT, self.acoustic_delay,
                               ", ".join(f"|{c}| {v:.3g} at ({x:.3g}, {y:.3g}) in {b!r}"
                                         for b, c, v, x, y in self.fv.fastest_faces()))
            dt_fv = max(dt_fv, min(least, longest))
        return dt_fv

    def _extrapolation_limit(self) -> float:
        """The longest step whose end the FV field may be sampled at (inf: never extrapolated)."""
        if self.time_coupling not in AHEAD_COUPLINGS:
            return math.inf
        return self.fv.extrapolation_horizon() - self.fv.time

    def substeps_for(self, dt: float) -> int:
        return substeps_within(dt, self.sph.stable_dt())

    def step(self, dt: float) -> None:
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt={dt} must be a finite number > 0")
        limit = self._extrapolation_limit()
        if dt > limit * (1.0 + 1e-9):
            raise ValueError(f"dt={dt:.6g} is longer than the {limit:.6g} ahead of its time the FV "
                             "field may be extrapolated to (stable_dt() respects it)")
        t_old, fv_steps = self.fv.time, self.fv.step_count
        t_new = t_old + dt
        substeps = self.substeps_for(dt)
        if self.iterations > 1:
            self._iterated_step(dt, substeps)
        else:
            saved = None
            if self.time_coupling not in AHEAD_COUPLINGS:
                with self.timers.stage("fv"):
                    if self.time_coupling == "predictor-corrector":
                        saved = self.fv_state()
                    self.fv.step(dt)
            self._sph_substeps(t_new, substeps)
            if self.time_coupling != "lagged":
                with self.timers.stage("fv"):
                    if saved is not None:
                        self.fv.load_state(saved, t_old, fv_steps)
                    self.fv.step(dt)
        self.sph_substeps += substeps
        self.step_count += 1

    def fv_state(self) -> dict[str, np.ndarray]:
        return {k: np.array(v, copy=True) for k, v in self.fv.state_arrays().items()}

    def _sph_substeps(self, t_new: float, substeps: int) -> None:
        """The SPH from its time to t_new in ``substeps`` equal steps, then captured."""
        if self.pressure_reference is not None:
            self.pressure_reference.invalidate()  # the FV field it reads has changed
        with self.timers.stage("sph"):
            advance_to(self.sph, t_new, substeps)
        with self.timers.stage("exchange"):
            self.fringe_source.capture()

    def _iterated_step(self, dt: float, substeps: int) -> None:
        """The exchange iterated within the step, under-relaxed (Aitken's rule, as
        partitioned fluid-structure codes do for added mass; Kuettler & Wall, Comput. Mech.
        43 (2008)): see docs/decisions.md, "SPH-FV time coupling".

        Pass k: the SPH from t^n to t^{n+1} against the FV field (pass 0: extrapolated from
        t^{n-1}, t^n; later: interpolated between t^n and the relaxed FV iterate at
        t^{n+1}, pressure included), then the FV step from t^n with its fringe at the new
        SPH state. The FV iterate is relaxed, ``x <- x + w (F(x) - x)``, until the largest
        change of its velocities, and of its pressure over rho0 U, falls below
        ``coupling_tolerance`` times U (:meth:`_speed_scale`)."""
        t_old, fv_steps = self.fv.time, self.fv.step_count
        t_new = t_old + dt
        sph_start = {k: np.array(v, copy=True) for k, v in self.sph.state_arrays().items()}
        sph_time, sph_steps = self.sph.time, self.sph.step_count
        fv_start = self.fv_state()
        prediction = predicted_state(fv_start, dt, self.fv.dt_old)
        current = None
        residual = None
        omega = self.relaxation
        for k in range(self.iterations):
            if k > 0:
                self.sph.load_state({n: v.copy() for n, v in sph_start.items()}, sph_time, sph_steps)
            self.read and self.read.clear()
            self._sph_substeps(t_new, substeps)
            with self.timers.stage("fv"):
                self.fv.load_state({n: v.copy() for n, v in fv_start.items()}, t_old, fv_steps)
                self.fv.step(dt)
                speed = self._speed_scale()
                scale = self.fv.rho0 * speed
                if self.quasi_newton is not None:
                    current = self._quasi_newton_pass(k, prediction if current is None else current,
                                                      scale, speed, t_new, fv_steps)
                    if current is None:
                        break
                    continue
                if current is None:
                    current = self.fv_state()
                    self.last_iterations = 1
                    # the FV answers the field the SPH ran against: the fixed point at once
                    if self._residual(exchange_vector(current, scale) - exchange_vector(prediction, scale),
                                      current) <= self.coupling_tolerance * speed:
                        break
                    continue
                new = self.fv_state()
                new_residual = exchange_vector(new, scale) - exchange_vector(current, scale)
                if residual is not None:
                    omega = aitken_factor(omega, residual, new_residual)
                residual = new_residual
                current = {n: current[n] + omega * (new[n] - current[n])
                           if np.issubdtype(current[n].dtype, np.floating) else new[n] for n in new}
                self.fv.load_state({n: v.copy() for n, v in current.items()}, t_new, fv_steps + 1)
                self.last_iterations = k + 1
                if self._residual(new_residual, new) <= self.coupling_tolerance * speed:
                    break
        # the next step starts from the relaxation this one needed (its loop is the same)
        self.relaxation = omega
        self.quasi_newton and self.quasi_newton.end_step()
        self.iterations_total += self.last_iterations

    def _quasi_newton_pass(self, k: int, read: dict[str, np.ndarray], scale: float, speed: float,
                           t_new: float, fv_steps: int) -> dict[str, np.ndarray] | None:
        """After pass ``k`` whose SPH read ``read``: None if the exchange ends (converged or out
        of passes: the FV keeps its answer), else the next iterate (:class:`QuasiNewton`), loaded."""
        new = self.fv_state()
        x, out = exchange_vector(read, 1.0), exchange_vector(new, 1.0)
        weights = exchange_weights(new, scale)
        self.last_iterations = k + 1
        if self._residual((out - x) * weights, new) <= self.coupling_tolerance * speed or k + 1 == self.iterations:
            return None
        following = with_exchange_vector(new, self.quasi_newton.next_input(x, out, weights))
        self.fv.load_state(following, t_new, fv_steps + 1)
        return following

    def _residual(self, residual: np.ndarray, state: dict[str, np.ndarray]) -> float:
        """The scaled residual's size in the exchange's norm (:func:`residual_size`)."""
        return residual_size(residual, self.norm, None if self.read is None else self.read.mask(state))

    def _speed_scale(self) -> float:
        """U of the iterated exchange's test: the FV's largest speed, at least the SPH's
        declared one (its sound speed is set from it: every coupled SPH has one)."""
        return max(float(self.fv.diagnostics()["max_speed"]), float(self.sph.params.velocity_scale))

    # -- diagnostics ----------------------------------------------------------------------
    def diagnostics(self) -> dict[str, float]:
        """Kinetic energy and enstrophy of the two sides, each point of the plane counted once
        (:mod:`hybrid.coupling.side_sums`), the exchange's counters, and the SPH's speed, mass
        and wall-body forces."""
        fv_energy, fv_enstrophy = fv_side_sums(self.fv, self.sph_region, self.split_level)
        sph_energy, sph_enstrophy = sph_side_sums(self.sph, self.sph_region)
        out = {"time": self.time, "kinetic_energy": fv_energy + sph_energy,
               "enstrophy": fv_enstrophy + sph_enstrophy,
               "kinetic_energy_fv": fv_energy, "kinetic_energy_sph": sph_energy,
               "enstrophy_fv": fv_enstrophy, "enstrophy_sph": sph_enstrophy,
               "sph_substeps": float(self.sph_substeps),
               "coupling_iterations": float(self.last_iterations),
               "coupling_relaxation": float(self.relaxation)}
        sph = self.sph.diagnostics()
        out["max_speed"] = sph["max_speed"]
        out["mass_sph"] = sph["mass"]
        out.update({k: v for k, v in sph.items() if k.startswith("force_")})  # the SPH wall bodies
        return out

    def watch(self) -> dict[str, Watched]:
        """The SPH domain's and the FV layout's watched quantities, and the FV pressure as
        the SPH would see it, ``|p| / (rho0 c0^2)`` mapped (:mod:`hybrid.coupling.pressure`),
        within the SPH's density bound: the pressure the loop between the two can drive."""
        out = {f"sph.{k}": w.prefixed("sph") for k, w in self.sph.watch().items()}
        out.update({f"fv.{k}": w.prefixed("fv") for k, w in self.fv.watch().items()})
        params = self.sph.params
        worst = None
        # the pressure as the ghosts see it: less the reference level where there is one
        level = 0.0 if self.pressure_reference is None else self.pressure_reference.level(self.time)
        for name, record in self.fv.output_fields().items():
            counted = self.fv.counted_cells(name)
            p = weakly_compressible_pressure(record.fields["p"] - level, params.rho0, params.c0) \
                if self.match_pressure else record.fields["p"] - level
            values = np.where(counted, np.abs(p), 0.0) / (params.rho0 * params.c0 ** 2)
            j, i = np.unravel_index(int(np.argmax(values)), values.shape)
            if worst is None or values[j, i] > worst[0]:
                worst = (float(values[j, i]), name, j, i, record)
        value, name, j, i, record = worst
        out["fv.pressure_as_density"] = Watched(
            value, None, float(self.sph.density_variation_bound),
            "|p|/(rho0 c0^2) of the FV pressure in the SPH's weakly compressible range",
            f"fv: cell (row {j}, column {i}) of block {name!r}",
            (float(record.x_centres[i]), float(record.y_centres[j])))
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
        arrays["coupling.relaxation"] = np.array([self.relaxation, float(self.iterations_total)])
        arrays.update({"coupling." + k: v for k, v in (self.quasi_newton.export() if self.quasi_newton else {}).items()})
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
        relaxation = arrays.get("coupling.relaxation")
        if relaxation is not None:
            self.relaxation = float(relaxation[0])
            self.iterations_total = int(relaxation[1])
        if self.quasi_newton is not None:
            self.quasi_newton.load({k[len("coupling."):]: v for k, v in arrays.items() if k.startswith("coupling.qn_")})
        self.step_count = int(step_count)

    # what a run keeps about its own history rather than about the flow
    _BOOKKEEPING_PREFIXES = ("sph.boundary", "coupling.relaxation", "coupling.qn_")

    def load_flow(self, arrays: dict[str, np.ndarray], time: float) -> None:
        """Start from another run's flow, ``arrays`` as its :meth:`state_arrays` gave them:
        its fluid particles (their pressure; their density from this model's sound speed, so
        that the sound speed may differ), cells and fringe levels, with this model's own walls, band
        ghosts and frozen layer (whose layers follow the kernel's radius; the ghosts take the
        FV's values at the first step) and its own bookkeeping (the bands' records, N0_k
        included, the exchange's relaxation and quasi-Newton columns as set up, its count of
        steps and passes from zero). For an option the layout does not depend on (the
        kernel's radius, the viscosity's form) varied from a developed flow; the spacing,
        grid and interfaces must be the same (docs/decisions.md, "A warm start takes the
        fluid, not the layers")."""
        mine = self.state_arrays()
        # the layout's arrays (a model not yet stepped holds no previous-step ones)
        differing = sorted(k for k, v in mine.items() if k.startswith("fv.") and np.ndim(v) > 0
                           and np.shape(arrays.get(k)) != np.shape(v))
        if differing:
            raise ValueError(f"load_flow: the FV's cells differ from this model's ({differing[:4]}): "
                             "the hole follows the overlap (fv overlap, by default a kernel radius and a cell), "
                             "which must be the same as the flow's run")
        theirs, own = arrays["sph.kind"] == ParticleKind.FLUID, mine["sph.kind"] != ParticleKind.FLUID
        particles = {f"sph.{name}": np.concatenate([np.asarray(arrays[f"sph.{name}"])[theirs],
                                                    np.asarray(mine[f"sph.{name}"])[own]])
                     for name in ALL_FIELDS}
        flow = {k: v for k, v in arrays.items() if not k.startswith(self._BOOKKEEPING_PREFIXES)}
        bookkeeping = {k: v for k, v in mine.items() if k.startswith(self._BOOKKEEPING_PREFIXES)}
        self.load_state({**flow, **particles, **bookkeeping}, time, 0)
        # the flow's pressure carries over, not its density: under another sound speed the same
        # density departure would be another pressure, p = c0^2 (rho - rho0)
        pa, params = self.sph.particles, self.sph.params
        fluid = pa.kind == ParticleKind.FLUID
        pa.rho[fluid] = params.rho0 + pa.p[fluid] / (params.c0 * params.c0)

    def parameters(self) -> dict[str, Any]:
        return {"model": "sph-fv", "split_level": self.split_level, "time_coupling": self.time_coupling,
                "match_pressure": self.match_pressure, "mls_order": self.mls_order,
                "coupling_iterations": self.iterations, "coupling_tolerance": self.coupling_tolerance,
                "pressure_level": self.pressure_level, "ghost_order": self.ghost_order,
                "relative_pressure": self.relative_pressure, "coupling_acceleration": self.acceleration,
                "coupling_reuse": self.reuse, "coupling_norm": self.norm, "sph": self.sph.parameters(), "fv": self.fv.parameters()}

    def output_fields(self) -> dict[str, ParticleOutput | GridOutput]:
        out = dict(self.sph.output_fields())
        out.update({"fv_" + name: record for name, record in self.fv.output_fields().items()})
        return out
