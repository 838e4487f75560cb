r"""Reference solution of the viscous standing gravity wave (linearised Navier-Stokes).

The problem (``validation.md``, "Standing gravity wave"): one wavelength ``lambda``, periodic
in x, depth ``H``, free-slip flat bottom at ``y = -H``, free surface flat at ``y = 0`` at
``t = 0``, gravity ``g``, ``nu = lambda sqrt(g lambda) / Re``, ``k = 2 pi / lambda``,
``w0^2 = g k tanh(k H)``, and the potential-flow start of amplitude ``A``::

    u = -A w0 cosh(k (y + H)) sin(kx) / sinh(kH),  v = A w0 sinh(k (y + H)) cos(kx) / sinh(kH).

Linearised equations
--------------------
With ``psi = Psi(y, t) sin kx``: ``u = Psi' sin kx``, ``v = -k Psi cos kx``, vorticity
``omega = v_x - u_y = -Om sin kx`` with ``Om = Psi'' - k^2 Psi``, elevation
``eta = E(t) cos kx`` and pressure ``p = -rho g y + P(y, t) cos kx``.

* bulk (curl of the momentum equation): ``Om_t = nu (Om'' - k^2 Om)``, i.e.
  ``d/dt (D^2 - k^2) Psi = nu (D^2 - k^2)^2 Psi``;
* x-momentum: ``Psi'_t = k P / rho + nu (Psi''' - k^2 Psi') = k P / rho + nu Om'``;
* bottom (free slip): ``Psi = 0``, ``Psi'' = 0`` (hence ``Om = 0``);
* surface, linearised at ``y = 0``: zero shear ``u_y + v_x = 0``, i.e.
  ``Psi'' + k^2 Psi = 0`` or ``Om = -2 k^2 Psi``; zero normal stress ``-p + 2 mu v_y = 0`` at
  ``y = eta`` with ``p(eta) = -rho g eta + P(0)``, i.e. ``P(0) / rho = g E - 2 nu k Psi'(0)``;
  kinematic ``E_t = v(0) / cos kx = -k Psi(0)``.

Eliminating ``P(0)`` with the x-momentum equation at ``y = 0`` gives the dynamic condition
``d/dt Psi'(0) = nu (Psi''' - 3 k^2 Psi')(0) + g k E = nu (Om'(0) - 2 k^2 Psi'(0)) + g k E``.
This is the condition validation.md poses; its other equations check out as well. With
``nu = 0``, ``Psi = a(t) sinh(k (y + H))`` satisfies bulk and bottom, and the two surface
equations give ``a'' = -g k tanh(kH) a``: the inviscid frequency ``w0``.

Normal modes
------------
For a time factor ``exp(n t)`` and ``m^2 = k^2 + n / nu`` (``Re m > 0``),
``Psi = a sinh(k (y + H)) + c sinh(m (y + H))`` satisfies bulk and bottom conditions, and the
two surface conditions have a non-trivial solution when

    ``(n + 2 nu k^2)^2 + g k tanh(kH) = 4 nu^2 k^3 m coth(mH) tanh(kH)``

(:func:`finite_depth_decay`); for ``H -> infinity`` it is Lamb's deep-water relation
``(n + 2 nu k^2)^2 + g k = 4 nu^2 k^3 m`` (:func:`deep_water_decay`).

Discretisation
--------------
``Om`` and ``Psi`` live on the ``N + 1`` Chebyshev-Lobatto points of ``[-H, 0]``. The state is
what stays continuous in time: ``z = (Om at the interior points, Psi'(0), E)``. Given ``z``,
``Psi`` solves ``(D^2 - k^2) Psi = Om`` at the interior points with ``Psi(-H) = 0`` and
``Psi'(0)`` given, and the boundary vorticities are ``Om(-H) = 0``, ``Om(0) = -2 k^2 Psi(0)``.
These are the algebraic rows of the descriptor system ``B q' = A q`` for
``q = (Om, Psi, E)`` at all points, eliminated exactly; what is left is the ODE ``z' = L z``.
The ``"exponential"`` scheme evaluates ``z(t) = exp(L t) z0`` through the eigen-decomposition
of ``L`` (condition number of the eigenvectors ~1e2): exact in time, any time grid at once.
The ``"bdf2"`` scheme integrates the full descriptor system (implicit Euler first step, then
BDF2, both L-stable) as an independent check of the elimination.

The potential-flow start violates the zero-shear condition, so a vorticity layer of
thickness ``sqrt(nu t)`` forms at once under the surface. The consistent initial state (the
``dt -> 0`` limit of any L-stable step of the descriptor system) keeps ``B q``: the interior
vorticity (zero), ``Psi'(0)`` and ``E``; so ``Psi`` is the potential-flow ``Psi`` to spectral
accuracy and only the surface vorticity jumps, to ``-2 k^2 Psi(0)``: ``E_k`` is continuous at
``t = 0`` as it is for the exact solution. (A fourth-order collocation in ``Psi`` alone
projects the start onto a state with too much kinetic energy and loses the wave eigenvalue
to round-off at large N; that is why the vorticity-stream-function form is used: see
docs/decisions.md, "The wave reference integrates vorticity and stream function".)

Diagnostics per wavelength and unit width: ``E_k = (rho lambda / 4) int (Psi'^2 + k^2 Psi^2)``,
``E_p = rho g lambda E^2 / 4``, enstrophy ``(lambda / 2) int Om^2 = int int omega^2 dx dy``,
dissipation ``D = mu (lambda / 2) int (4 k^2 Psi'^2 + (Psi'' + k^2 Psi)^2) = 2 mu int int e:e``
with ``d(E_k + E_p)/dt = -D``. The integrals are exact for the interpolating polynomials
(Gauss-Legendre). ``E_k(0) = rho g A^2 lambda / 4``; at ``t = 0`` enstrophy and dissipation
are those of the potential start (zero and ``8 nu k^2 E_k(0)``), which the exact solution
tends to; the discrete state there holds the surface vorticity jump on one point.

Accuracy (depth 0.5, Re 500 and 1500): ``E_k / E_k(0)`` changes by < 1e-9 over
``0 <= t <= 10`` from ``n_cheb = 96`` to 128; the enstrophy by < 1e-9 for ``t >= 0.01`` (earlier
the surface layer is thinner than the grid). Deeper tanks need more points (depth 3:
``n_cheb = 192`` for 1e-9).
"""
from __future__ import annotations

import functools
import logging
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg

from hybrid.protocol import FieldSample
from hybrid.solutions.analytic import as_sample_points
from hybrid.solutions.chebyshev import _interpolation_matrix, chebyshev_differentiation
from hybrid.solutions.standing_wave_theory import (_positive, _sinh_ratio, _viscosity,
                                                   inviscid_frequency)

__all__ = [
    "SCHEMES",
    "StandingWaveHistory",
    "StandingWaveReference",
    "standing_wave_history",
]

logger = logging.getLogger(__name__)

SCHEMES = ("exponential", "bdf2")
_DEFAULT_BDF_DT = 1e-3
# Eigenvector bases worse than this are not trusted; exp(L t) is then formed directly.
_MAX_EIGENVECTOR_CONDITION = 1e10
_TIME_CHUNK = 2048


def _as_times(t: Any) -> tuple[np.ndarray, bool]:
    times = np.asarray(t, dtype=float)
    scalar = times.ndim == 0
    times = np.atleast_1d(times)
    if times.ndim != 1:
        raise ValueError(f"t must be a scalar or a 1-D array, got shape {times.shape}")
    if not np.all(np.isfinite(times)) or (times.size and times.min() < 0.0):
        raise ValueError(
            f"t must be finite and >= 0, got values in [{np.min(times)}, {np.max(times)}]"
        )
    return times, scalar


@dataclass(frozen=True)
class StandingWaveHistory:
    """Reference histories on a time grid (per wavelength and unit width)."""

    times: np.ndarray
    kinetic_energy: np.ndarray
    kinetic_energy_normalised: np.ndarray
    potential_energy: np.ndarray
    enstrophy: np.ndarray
    enstrophy_normalised: np.ndarray
    surface_elevation: np.ndarray

    def as_dict(self) -> dict[str, list[float]]:
        return {name: getattr(self, name).tolist() for name in self.__dataclass_fields__}


class StandingWaveReference:
    """Linearised Navier-Stokes solution of the standing wave (see the module docstring).

    ``re`` is ``lambda sqrt(g lambda) / nu``; ``n_cheb`` is the polynomial degree in y (there
    are ``n_cheb + 1`` points); ``scheme`` is ``"exponential"`` (exact in time, the default)
    or ``"bdf2"`` (implicit Euler start then BDF2 on the descriptor system, step ``dt``,
    default 1e-3; ``dt`` applies to this scheme only).
    """

    def __init__(
        self,
        re: float,
        depth: float = 0.5,
        wavelength: float = 1.0,
        gravity: float = 1.0,
        amplitude: float = 0.01,
        rho0: float = 1.0,
        n_cheb: int = 96,
        dt: float | None = None,
        scheme: str = "exponential",
    ) -> None:
        self.re = _positive("re", re)
        self.depth = _positive("depth", depth)
        self.wavelength = _positive("wavelength", wavelength)
        self.gravity = _positive("gravity", gravity)
        self.amplitude = _positive("amplitude", amplitude)
        self.rho0 = _positive("rho0", rho0)
        if isinstance(n_cheb, bool) or not isinstance(n_cheb, (int, np.integer)) or not (
            16 <= n_cheb <= 512
        ):
            raise ValueError(f"n_cheb must be an integer in [16, 512], got {n_cheb!r}")
        if scheme not in SCHEMES:
            raise ValueError(f"scheme must be one of {SCHEMES}, got {scheme!r}")
        if scheme == "exponential" and dt is not None:
            raise ValueError("dt applies to scheme='bdf2' only; the exponential scheme is exact "
                             f"in time (got dt={dt})")
        self.scheme = scheme
        self.dt = _positive("dt", dt) if dt is not None else (
            _DEFAULT_BDF_DT if scheme == "bdf2" else None)
        if self.dt is not None and not self.dt <= 1.0:
            raise ValueError(f"dt must lie in (0, 1], got {self.dt}")
        self.n_cheb = int(n_cheb)
        self.wavenumber = 2.0 * math.pi / self.wavelength
        self.nu = _viscosity(self.re, self.wavelength, self.gravity)
        self.inviscid_frequency = inviscid_frequency(self.depth, self.wavelength, self.gravity)
        self.initial_kinetic_energy = (
            self.rho0 * self.gravity * self.amplitude**2 * self.wavelength / 4.0)
        self._build_operators()
        if scheme == "exponential":
            self._build_modal_solution()
        else:
            self._build_bdf2()

    # ----------------------------------------------------------------------------- set-up
    def _build_operators(self) -> None:
        n = self.n_cheb
        k = self.wavenumber
        nu = self.nu
        depth = self.depth
        nodes, (d1, d2) = chebyshev_differentiation(n + 1, 2)
        self._nodes = nodes
        self.y_nodes = (nodes - 1.0) * depth / 2.0  # y_0 = 0 (surface), y_n = -H (bottom)
        d1 = d1 * (2.0 / depth)
        d2 = d2 * (2.0 / depth) ** 2
        identity = np.eye(n + 1)
        laplacian = d2 - k * k * identity
        inner = np.arange(1, n)
        self._d1 = d1
        self._laplacian = laplacian
        self._inner = inner
        # State z = (Om at inner points [n-1], Psi'(0), E); Psi = S z, nodal Om = W z.
        self.index_surface_velocity = n - 1
        self.index_elevation = n
        poisson = np.zeros((n + 1, n + 1))
        poisson[inner] = laplacian[inner]
        poisson[0] = d1[0]
        poisson[n] = identity[n]
        sources = np.zeros((n + 1, n + 1))
        sources[inner, inner - 1] = 1.0
        sources[0, self.index_surface_velocity] = 1.0
        psi_of_state = np.linalg.solve(poisson, sources)
        vorticity_of_state = np.zeros((n + 1, n + 1))
        vorticity_of_state[inner, inner - 1] = 1.0
        vorticity_of_state[0] = -2.0 * k * k * psi_of_state[0]
        generator = np.zeros((n + 1, n + 1))
        generator[: n - 1] = nu * (laplacian[inner] @ vorticity_of_state)
        generator[n - 1] = nu * (d1[0] @ vorticity_of_state)
        generator[n - 1, self.index_surface_velocity] -= 2.0 * nu * k * k
        generator[n - 1, self.index_elevation] += self.gravity * k
        generator[n] = -k * psi_of_state[0]
        self._psi_of_state = psi_of_state
        self._vorticity_of_state = vorticity_of_state
        self.generator = generator
        initial = np.zeros(n + 1)
        initial[self.index_surface_velocity] = (
            -self.amplitude * self.inviscid_frequency / math.tanh(k * depth))
        self.initial_state = initial

        # Quadratic forms, exact for the interpolants: even Gauss-Legendre count >= n + 2.
        n_gauss = n + 2 if n % 2 == 0 else n + 3
        gauss_nodes, gauss_weights = np.polynomial.legendre.leggauss(n_gauss)
        to_gauss = _interpolation_matrix(nodes, gauss_nodes)
        weights = gauss_weights * depth / 2.0
        psi_g = to_gauss @ psi_of_state
        dpsi_g = to_gauss @ (d1 @ psi_of_state)
        vort_g = to_gauss @ vorticity_of_state
        shear_g = vort_g + 2.0 * k * k * psi_g  # Psi'' + k^2 Psi

        def gram(a: np.ndarray, b: np.ndarray | None = None) -> np.ndarray:
            b = a if b is None else b
            return a.T @ (weights[:, None] * b)

        lam = self.wavelength
        self._kinetic_form = self.rho0 * lam / 4.0 * (gram(dpsi_g) + k * k * gram(psi_g))
        self._enstrophy_form = lam / 2.0 * gram(vort_g)
        self._dissipation_form = self.rho0 * nu * lam / 2.0 * (
            4.0 * k * k * gram(dpsi_g) + gram(shear_g))

    def _build_modal_solution(self) -> None:
        eigenvalues, vectors = np.linalg.eig(self.generator)
        condition = np.linalg.cond(vectors)
        self.eigenvalues = eigenvalues
        if condition < _MAX_EIGENVECTOR_CONDITION:
            self._modal_vectors = vectors
            self._modal_coefficients = np.linalg.solve(vectors, self.initial_state.astype(complex))
        else:
            logger.warning("eigenvector condition %.2e: using exp(L t) per time", condition)
            self._modal_vectors = None
            self._modal_coefficients = None
        logger.debug("standing-wave reference re=%g n_cheb=%d: eigenvector condition %.2e",
                     self.re, self.n_cheb, condition)

    def _build_bdf2(self) -> None:
        """Descriptor system B q' = A q for q = (Om [n+1], Psi [n+1], E) at all points."""
        n = self.n_cheb
        k = self.wavenumber
        nu = self.nu
        size = 2 * n + 3
        om = np.arange(n + 1)
        ps = n + 1 + np.arange(n + 1)
        elevation = 2 * n + 2
        b = np.zeros((size, size))
        a = np.zeros((size, size))
        for r in self._inner:
            b[r, om[r]] = 1.0
            a[r, om] = nu * self._laplacian[r]
            a[n + 1 + r, ps] = self._laplacian[r]
            a[n + 1 + r, om[r]] = -1.0
        a[0, om[0]] = 1.0
        a[0, ps[0]] = 2.0 * k * k
        a[n, om[n]] = 1.0
        b[n + 1, ps] = self._d1[0]
        a[n + 1, om] = nu * self._d1[0]
        a[n + 1, ps] = -2.0 * nu * k * k * self._d1[0]
        a[n + 1, elevation] = self.gravity * k
        a[2 * n + 1, ps[n]] = 1.0
        b[elevation, elevation] = 1.0
        a[elevation, ps[0]] = -k
        dt = self.dt
        self._descriptor = (b, a)
        self._euler = scipy.linalg.lu_factor(b - dt * a)
        self._bdf2 = scipy.linalg.lu_factor(3.0 * b - 2.0 * dt * a)
        q0 = np.zeros(size)
        q0[ps] = -(self.amplitude * self.inviscid_frequency / k) * _sinh_ratio(
            k, self.y_nodes, self.depth)
        self._bdf_indices = (om, ps, elevation)
        self._bdf_previous = None
        self._bdf_current = q0
        self._bdf_states = [self.initial_state.copy()]
        self.eigenvalues = np.linalg.eigvals(self.generator)

    # ------------------------------------------------------------------------- evolution
    def _bdf2_advance_to(self, n_steps: int) -> None:
        b, _ = self._descriptor
        om, ps, elevation = self._bdf_indices
        inner = self._inner
        while len(self._bdf_states) <= n_steps:
            if self._bdf_previous is None:
                new = scipy.linalg.lu_solve(self._euler, b @ self._bdf_current)
            else:
                new = scipy.linalg.lu_solve(
                    self._bdf2, b @ (4.0 * self._bdf_current - self._bdf_previous))
            self._bdf_previous, self._bdf_current = self._bdf_current, new
            state = np.empty(self.n_cheb + 1)
            state[: self.n_cheb - 1] = new[om[inner]]
            state[self.index_surface_velocity] = self._d1[0] @ new[ps]
            state[self.index_elevation] = new[elevation]
            self._bdf_states.append(state)

    def _bdf2_states(self, times: np.ndarray) -> np.ndarray:
        """Cubic Lagrange interpolation between BDF2 steps (exact at multiples of dt)."""
        dt = self.dt
        position = times / dt
        nearest = np.rint(position)
        on_grid = np.abs(position - nearest) <= 1e-9 * np.maximum(1.0, position)
        last = int(np.ceil(position.max())) + 2 if times.size else 0
        self._bdf2_advance_to(max(last, 3))
        history = np.asarray(self._bdf_states)
        states = np.empty((history.shape[1], times.size))
        grid_index = nearest.astype(int)
        states[:, on_grid] = history[grid_index[on_grid]].T
        off = np.nonzero(~on_grid)[0]
        if off.size:
            base = np.clip(np.floor(position[off]).astype(int) - 1, 0, None)
            local = position[off] - base
            stencil = np.arange(4)
            weights = np.ones((off.size, 4))
            for i in stencil:
                for j in stencil:
                    if i != j:
                        weights[:, i] *= (local - j) / (i - j)
            states[:, off] = np.einsum("pk,pks->sp", weights, history[base[:, None] + stencil])
        return states

    def _exponential_states(self, times: np.ndarray) -> np.ndarray:
        states = np.empty((self.initial_state.size, times.size))
        if self._modal_vectors is None:
            for i, t in enumerate(times):
                states[:, i] = scipy.linalg.expm(self.generator * t) @ self.initial_state
            return states
        for start in range(0, times.size, _TIME_CHUNK):
            chunk = times[start:start + _TIME_CHUNK]
            growth = np.exp(np.multiply.outer(self.eigenvalues, chunk))
            states[:, start:start + _TIME_CHUNK] = (
                self._modal_vectors @ (growth * self._modal_coefficients[:, None])).real
        # The modal sum reproduces z0 only to round-off; t = 0 is the start itself.
        states[:, times == 0.0] = self.initial_state[:, None]
        return states

    def states(self, t: Any) -> np.ndarray:
        """The state z = (Om at interior points, Psi'(0), E) at times t, shape (n_cheb+1, nt)."""
        times, _ = _as_times(t)
        if self.scheme == "exponential":
            return self._exponential_states(times)
        return self._bdf2_states(times)

    def _quadratic(self, form: np.ndarray, t: Any) -> np.ndarray | float:
        times, scalar = _as_times(t)
        states = self.states(times)
        values = np.einsum("it,ij,jt->t", states, form, states)
        return float(values[0]) if scalar else values

    # ----------------------------------------------------------------------- diagnostics
    def kinetic_energy(self, t: Any) -> np.ndarray | float:
        """E_k(t) per wavelength and unit width (``(rho/2) int int |u|^2``)."""
        return self._quadratic(self._kinetic_form, t)

    def normalised_kinetic_energy(self, t: Any) -> np.ndarray | float:
        """E_k(t) / E_k(0), with ``E_k(0) = rho g A^2 lambda / 4`` of the potential start."""
        return self.kinetic_energy(t) / self.initial_kinetic_energy

    def enstrophy(self, t: Any) -> np.ndarray | float:
        """``int int omega^2 dx dy`` per wavelength and unit width (zero at t = 0)."""
        times, scalar = _as_times(t)
        values = self._quadratic(self._enstrophy_form, times)
        values[times == 0.0] = 0.0
        return float(values[0]) if scalar else values

    @property
    def enstrophy_scale(self) -> float:
        """``k^2 int int |u(0)|^2 = 2 k^2 E_k(0) / rho``: the enstrophy normalisation."""
        return 2.0 * self.wavenumber**2 * self.initial_kinetic_energy / self.rho0

    def normalised_enstrophy(self, t: Any) -> np.ndarray | float:
        """Enstrophy divided by :attr:`enstrophy_scale`."""
        return self.enstrophy(t) / self.enstrophy_scale

    def surface_elevation(self, t: Any) -> np.ndarray | float:
        """Amplitude E(t) of the elevation ``eta = E(t) cos kx``."""
        times, scalar = _as_times(t)
        values = self.states(times)[self.index_elevation]
        return float(values[0]) if scalar else values

    def potential_energy(self, t: Any) -> np.ndarray | float:
        """``rho g lambda E^2 / 4`` per wavelength and unit width (zero at t = 0)."""
        return self.rho0 * self.gravity * self.wavelength / 4.0 * self.surface_elevation(t) ** 2

    def dissipation_rate(self, t: Any) -> np.ndarray | float:
        """``2 mu int int e:e``, which equals ``-d(E_k + E_p)/dt``.

        At t = 0 it is that of the potential start, ``8 nu k^2 E_k(0)``, the limit of the
        exact solution; the discrete state there carries the unresolved surface jump."""
        times, scalar = _as_times(t)
        values = self._quadratic(self._dissipation_form, times)
        values[times == 0.0] = 8.0 * self.nu * self.wavenumber**2 * self.initial_kinetic_energy
        return float(values[0]) if scalar else values

    def history(self, t: Any) -> StandingWaveHistory:
        """All scalar histories on the time grid t (one evaluation of the state)."""
        times, _ = _as_times(t)
        states = self.states(times)
        kinetic = np.einsum("it,ij,jt->t", states, self._kinetic_form, states)
        enstrophy = np.einsum("it,ij,jt->t", states, self._enstrophy_form, states)
        enstrophy[times == 0.0] = 0.0
        elevation = states[self.index_elevation]
        return StandingWaveHistory(
            times=times.copy(),
            kinetic_energy=kinetic,
            kinetic_energy_normalised=kinetic / self.initial_kinetic_energy,
            potential_energy=self.rho0 * self.gravity * self.wavelength / 4.0 * elevation**2,
            enstrophy=enstrophy,
            enstrophy_normalised=enstrophy / self.enstrophy_scale,
            surface_elevation=elevation.copy(),
        )

    def wave_eigenvalue(self) -> complex:
        """The least-damped oscillating eigenvalue of L (``Im > 0``): the discrete wave mode."""
        oscillating = self.eigenvalues[self.eigenvalues.imag > 0.0]
        if oscillating.size == 0:
            raise ValueError(f"no oscillating mode at re = {self.re}: the wave is overdamped")
        return complex(oscillating[np.argmax(oscillating.real)])

    # ---------------------------------------------------------------------------- fields
    def _profiles(self, y: np.ndarray, t: float) -> dict[str, np.ndarray]:
        slack = 1e-12 * self.depth
        if y.size and (y.min() < -self.depth - slack or y.max() > slack):
            raise ValueError(
                f"y must lie in the fluid at rest, [{-self.depth}, 0], got values in "
                f"[{y.min()}, {y.max()}]"
            )
        times, scalar = _as_times(t)
        if not scalar:
            raise ValueError(f"t must be a scalar here, got shape {times.shape}")
        state = self.states(times)[:, 0]
        psi = self._psi_of_state @ state
        dpsi = self._d1 @ psi
        x_ref = np.clip(2.0 * np.ravel(y) / self.depth + 1.0, -1.0, 1.0)
        to_points = _interpolation_matrix(self._nodes, x_ref)
        shape = y.shape
        # The perturbation pressure is harmonic (divergence of the linear momentum equation)
        # with P' = 0 at the bottom (v = 0 and Om = 0 there) and the normal-stress value at
        # the surface: P = rho (g E - 2 nu k Psi'(0)) cosh(k (y + H)) / cosh(kH). Taking it
        # so avoids the surface-layer derivatives that are singular as t -> 0.
        k = self.wavenumber
        surface = self.rho0 * (self.gravity * state[self.index_elevation]
                               - 2.0 * self.nu * k * state[self.index_surface_velocity])
        y_clipped = np.clip(y, -self.depth, 0.0)
        depth_factor = (np.exp(k * y_clipped) * (1.0 + np.exp(-2.0 * k * (y_clipped + self.depth)))
                        / (1.0 + math.exp(-2.0 * k * self.depth)))
        return {
            "psi": (to_points @ psi).reshape(shape),
            "dpsi": (to_points @ dpsi).reshape(shape),
            "pressure": surface * depth_factor,
        }

    def velocity(self, x: Any, y: Any, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(u, v) at points (x, y) (shapes broadcast, ``-H <= y <= 0``) at time t."""
        x_arr, y_arr = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        profiles = self._profiles(y_arr, t)
        kx = self.wavenumber * x_arr
        return profiles["dpsi"] * np.sin(kx), -self.wavenumber * profiles["psi"] * np.cos(kx)

    def pressure(self, x: Any, y: Any, t: float) -> np.ndarray:
        """Total pressure ``-rho g y + P(y, t) cos kx`` (linearised) at points (x, y), with
        ``P = rho (g E - 2 nu k Psi'(0)) cosh(k (y + H)) / cosh(kH)``."""
        x_arr, y_arr = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        profiles = self._profiles(y_arr, t)
        return (-self.rho0 * self.gravity * y_arr
                + profiles["pressure"] * np.cos(self.wavenumber * x_arr))

    def sample(self, x: Any, y: Any, t: float) -> FieldSample:
        """p, u, v at points (x, y) at time t (the ``ExternalSolution`` protocol)."""
        x_arr, y_arr = as_sample_points(x, y)
        profiles = self._profiles(y_arr, t)
        kx = self.wavenumber * x_arr
        return FieldSample(
            -self.rho0 * self.gravity * y_arr + profiles["pressure"] * np.cos(kx),
            profiles["dpsi"] * np.sin(kx),
            -self.wavenumber * profiles["psi"] * np.cos(kx),
        )

    def parameters(self) -> dict[str, Any]:
        return {
            "re": self.re,
            "depth": self.depth,
            "wavelength": self.wavelength,
            "gravity": self.gravity,
            "amplitude": self.amplitude,
            "rho0": self.rho0,
            "n_cheb": self.n_cheb,
            "dt": self.dt,
            "scheme": self.scheme,
        }


@functools.lru_cache(maxsize=16)
def _cached_reference(re: float, depth: float, wavelength: float, gravity: float,
                      amplitude: float, rho0: float, n_cheb: int) -> StandingWaveReference:
    return StandingWaveReference(re, depth=depth, wavelength=wavelength, gravity=gravity,
                                 amplitude=amplitude, rho0=rho0, n_cheb=n_cheb)


def standing_wave_history(
    re: float,
    times: Any,
    depth: float = 0.5,
    wavelength: float = 1.0,
    gravity: float = 1.0,
    amplitude: float = 0.01,
    rho0: float = 1.0,
    n_cheb: int = 96,
) -> StandingWaveHistory:
    """Reference histories (exact-in-time scheme) on ``times``; the solver set-up is cached
    per parameter set, so repeated calls cost one matrix product per time chunk."""
    reference = _cached_reference(float(re), float(depth), float(wavelength), float(gravity),
                                  float(amplitude), float(rho0), int(n_cheb))
    return reference.history(times)
