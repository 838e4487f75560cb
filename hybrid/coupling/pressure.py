"""Pressure seen across a weakly compressible / incompressible interface.

The SPH is weakly compressible, ``p = c0^2 (rho - rho0)``, the FV solver incompressible
with density ``rho0``. Their momentum equations agree when the incompressible pressure over
``rho0`` equals the barotropic enthalpy of the SPH, ``int dp / rho = c0^2 ln(rho / rho0)``:

    p_incompressible = rho0 c0^2 ln(1 + p / (rho0 c0^2)),
    p                = rho0 c0^2 (exp(p_incompressible / (rho0 c0^2)) - 1).

The two differ at second order in ``p / (rho0 c0^2)``; under gravity that is not small
next to the wave. The SPH column at rest has ``dp/dy = -rho g`` (exponential in depth), the
FV one ``-rho0 g y``: passing the FV pressure through unchanged gives the ghosts a
hydrostatic gradient ``g^2 |y| / c0^2`` off the fluid's (comparable with the wave's own
acceleration ``w^2 A`` at the bottom of the standing wave's SPH band), a force the fluid
next to the band then feels at every step. Mapped, both columns are at rest (see
docs/decisions.md, "Pressures mapped across the SPH-FV overlap").
"""
from __future__ import annotations

import numpy as np

from hybrid.protocol import ExternalSolution, FieldSample


def weakly_compressible_pressure(p_incompressible: np.ndarray, rho0: float, c0: float) -> np.ndarray:
    """The SPH pressure whose enthalpy matches ``p_incompressible / rho0``."""
    scale = rho0 * c0 * c0
    return scale * np.expm1(np.asarray(p_incompressible, dtype=float) / scale)


def incompressible_pressure(p: np.ndarray, rho0: float, c0: float) -> np.ndarray:
    """Inverse of :func:`weakly_compressible_pressure`."""
    scale = rho0 * c0 * c0
    return scale * np.log1p(np.asarray(p, dtype=float) / scale)


class _PressureView:
    """Another solution's u, v as they are and its pressure through ``mapping``."""

    mapping = staticmethod(weakly_compressible_pressure)

    def __init__(self, source: ExternalSolution, rho0: float, c0: float) -> None:
        if not (rho0 > 0 and c0 > 0):
            raise ValueError(f"rho0={rho0} and c0={c0} must be > 0")
        self.source = source
        self.rho0 = float(rho0)
        self.c0 = float(c0)

    def sample(self, x: np.ndarray, y: np.ndarray, t: float) -> FieldSample:
        s = self.source.sample(x, y, t)
        return FieldSample(p=self.mapping(s.p, self.rho0, self.c0), u=s.u, v=s.v)


class RelativeToReference:
    """Another solution's u, v as they are and its pressure less its mean over fixed
    reference points at the same time: the pressure level taken out.

    An incompressible solution's pressure level is a gauge; a weakly compressible SPH domain
    with no free surface turns that level into a compression, ``rho - rho0 = p / c0^2``, and
    then carries the external mass flux at a lower speed. Seen relative to a reference, the
    SPH holds only the pressure differences, its mean density stays at ``rho0`` (see
    docs/decisions.md, "The ghosts of an SPH domain without a free surface see the FV
    pressure relative to its band mean"). The other direction needs no counterpart where
    the receiver takes the SPH's level out itself (the FV layout's own gauge)."""

    def __init__(self, source: ExternalSolution, x: np.ndarray, y: np.ndarray) -> None:
        self.source = source
        self.x = np.array(x, dtype=float).ravel()
        self.y = np.array(y, dtype=float).ravel()
        if self.x.size == 0 or self.x.size != self.y.size:
            raise ValueError(f"reference points: give at least one point, x and y of one length "
                             f"(got {self.x.size} and {self.y.size})")
        self._cached: tuple[float, float] | None = None

    def level(self, t: float) -> float:
        """The source's mean pressure over the reference points at ``t`` (kept for the
        interfaces sampled at the same stage time)."""
        t = float(t)
        if self._cached is None or self._cached[0] != t:
            self._cached = (t, float(np.mean(self.source.sample(self.x, self.y, t).p)))
        return self._cached[1]

    def invalidate(self) -> None:
        """Forget the cached level: the source changed at the same time (an iterated step)."""
        self._cached = None

    def sample(self, x: np.ndarray, y: np.ndarray, t: float) -> FieldSample:
        s = self.source.sample(x, y, t)
        return FieldSample(p=np.asarray(s.p, dtype=float) - self.level(t), u=s.u, v=s.v)


class AsWeaklyCompressible(_PressureView):
    """An incompressible solution seen by an SPH domain (``rho0``, ``c0``): same u, v, the
    pressure mapped by :func:`weakly_compressible_pressure`."""

    mapping = staticmethod(weakly_compressible_pressure)


class AsIncompressible(_PressureView):
    """An SPH (weakly compressible) solution seen by the incompressible solver: the pressure
    mapped by :func:`incompressible_pressure`."""

    mapping = staticmethod(incompressible_pressure)
