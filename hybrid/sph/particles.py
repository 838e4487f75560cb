"""Particle storage: a structure of arrays with a kind per particle.

Arrays (all of length ``capacity``; only the first ``n`` entries are particles):

=========  =======  ==========================================================
``x, y``   float64  position
``u, v``   float64  velocity (for WALL particles: the prescribed wall velocity)
``rho``    float64  density
``p``      float64  pressure
``m``      float64  mass
``kind``   int8     :class:`ParticleKind`
``owner``  int16    interface index for GHOST / FROZEN particles, -1 otherwise
``free_slip`` int8  WALL particles only: 1 = free-slip, 0 = no-slip
=========  =======  ==========================================================

Capacity is over-allocated (grown by half when full) so that interfaces can add ghosts
every step without reallocating; the public attributes ``x, y, ...`` are views of the
first ``n`` entries and are refreshed after every ``add`` / ``remove`` / ``permute``, so
never keep a reference to them across those calls.
"""
from __future__ import annotations

from enum import IntEnum
from typing import Iterable

import numpy as np

from hybrid.sph import kinds


class ParticleKind(IntEnum):
    """What a particle does in the equations.

    FLUID: gets the SPH right-hand side. WALL: fixed dummy particle, pressure and
    velocity extrapolated from the fluid. GHOST: neighbour in every sum, values set from
    outside, moved with its own velocity. FROZEN: in no SPH sum (packing only).
    """

    FLUID = kinds.FLUID
    WALL = kinds.WALL
    GHOST = kinds.GHOST
    FROZEN = kinds.FROZEN


FLOAT_FIELDS: tuple[str, ...] = ("x", "y", "u", "v", "rho", "p", "m")
INT_FIELDS: dict[str, type] = {"kind": np.int8, "owner": np.int16, "free_slip": np.int8}
INT_DEFAULTS: dict[str, int] = {"kind": int(ParticleKind.FLUID), "owner": -1, "free_slip": 0}
ALL_FIELDS: tuple[str, ...] = FLOAT_FIELDS + tuple(INT_FIELDS)

_MIN_CAPACITY = 16


class Particles:
    """A 2-D particle set stored as a structure of arrays (see the module docstring)."""

    def __init__(self, capacity: int = 0) -> None:
        if capacity < 0:
            raise ValueError(f"capacity={capacity} must be >= 0")
        self._capacity = max(int(capacity), _MIN_CAPACITY)
        self._store: dict[str, np.ndarray] = {}
        for name in FLOAT_FIELDS:
            self._store[name] = np.zeros(self._capacity, dtype=np.float64)
        for name, dtype in INT_FIELDS.items():
            self._store[name] = np.full(self._capacity, INT_DEFAULTS[name], dtype=dtype)
        self.n = 0
        self._refresh_views()

    # -- construction -------------------------------------------------------------
    @classmethod
    def from_arrays(cls, **arrays: np.ndarray) -> "Particles":
        """A new set holding the given arrays (``x`` and ``y`` required)."""
        particles = cls(capacity=len(np.atleast_1d(arrays.get("x", []))))
        particles.add(**arrays)
        return particles

    def _refresh_views(self) -> None:
        for name in ALL_FIELDS:
            setattr(self, name, self._store[name][: self.n])

    @property
    def capacity(self) -> int:
        return self._capacity

    def _grow(self, needed: int) -> None:
        if needed <= self._capacity:
            return
        new_capacity = max(needed, self._capacity + self._capacity // 2, _MIN_CAPACITY)
        for name, old in self._store.items():
            fill = INT_DEFAULTS.get(name, 0)
            new = np.full(new_capacity, fill, dtype=old.dtype)
            new[: self.n] = old[: self.n]
            self._store[name] = new
        self._capacity = new_capacity

    # -- editing ---------------------------------------------------------------------
    def add(self, **arrays: np.ndarray | float | int) -> np.ndarray:
        """Append particles; returns their indices.

        ``x`` and ``y`` are required (1-D, equal length); every other field may be an
        array of that length or a scalar, and defaults to 0 (``kind`` FLUID, ``owner`` -1).
        """
        unknown = set(arrays) - set(ALL_FIELDS)
        if unknown:
            raise ValueError(f"unknown particle fields {sorted(unknown)}; allowed: {ALL_FIELDS}")
        if "x" not in arrays or "y" not in arrays:
            raise ValueError("add() needs both x and y")
        x = np.atleast_1d(np.asarray(arrays["x"], dtype=np.float64))
        count = x.shape[0]
        for name, values in arrays.items():
            values = np.asarray(values)
            if values.ndim > 1 or (values.ndim == 1 and values.shape[0] != count):
                raise ValueError(
                    f"field {name!r} has shape {values.shape}; expected ({count},) or a scalar"
                )
        start = self.n
        self._grow(start + count)
        for name in ALL_FIELDS:
            target = self._store[name]
            if name in arrays:
                target[start : start + count] = arrays[name]
            else:
                target[start : start + count] = INT_DEFAULTS.get(name, 0)
        self.n = start + count
        self._refresh_views()
        return np.arange(start, start + count)

    def remove(self, mask: np.ndarray) -> None:
        """Delete the particles where ``mask`` (boolean, length n) is true, keeping order."""
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != (self.n,):
            raise ValueError(f"mask has shape {mask.shape}; expected ({self.n},)")
        keep = np.flatnonzero(~mask)
        count = keep.shape[0]
        for name in ALL_FIELDS:
            store = self._store[name]
            store[:count] = store[keep]
        self.n = count
        self._refresh_views()

    def permute(self, order: np.ndarray) -> None:
        """Reorder every per-particle array together: new[k] = old[order[k]]."""
        order = np.asarray(order)
        if order.shape != (self.n,):
            raise ValueError(f"order has shape {order.shape}; expected ({self.n},)")
        for name in ALL_FIELDS:
            store = self._store[name]
            store[: self.n] = store[: self.n][order]
        self._refresh_views()

    def copy(self) -> "Particles":
        """A deep copy with the same capacity."""
        other = Particles(capacity=self._capacity)
        for name in ALL_FIELDS:
            other._store[name][:] = self._store[name]
        other.n = self.n
        other._refresh_views()
        return other

    # -- queries ---------------------------------------------------------------------
    def indices_of(self, kinds: ParticleKind | Iterable[ParticleKind]) -> np.ndarray:
        """Indices of particles of the given kind(s)."""
        if isinstance(kinds, (int, ParticleKind)):
            return np.flatnonzero(self.kind == int(kinds))
        return np.flatnonzero(np.isin(self.kind, [int(k) for k in kinds]))

    def count(self, kind: ParticleKind) -> int:
        return int(np.count_nonzero(self.kind == int(kind)))

    def arrays(self) -> dict[str, np.ndarray]:
        """Copies of every field (length n)."""
        return {name: getattr(self, name).copy() for name in ALL_FIELDS}

    def nbytes(self) -> int:
        return sum(a.nbytes for a in self._store.values())

    def __len__(self) -> int:
        return self.n

    def __repr__(self) -> str:
        counts = ", ".join(f"{k.name.lower()}={self.count(k)}" for k in ParticleKind)
        return f"Particles(n={self.n}, {counts}, capacity={self._capacity})"
