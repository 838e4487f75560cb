"""The pieces of the iterated SPH-FV exchange that do not need the coupled model
(:meth:`hybrid.coupling.sph_fv.CoupledSPHFV._iterated_step`; docs/decisions.md, "SPH-FV time
coupling"): the FV state as one residual vector, the field the first pass's ghosts read,
Aitken's under-relaxation (Kuettler & Wall, Comput. Mech. 43 (2008)) and the quasi-Newton
step that may replace it (:class:`QuasiNewton`)."""
from __future__ import annotations

import math

import numpy as np

INITIAL_RELAXATION = 0.5
"""Aitken's rule's first factor (later steps start from the previous step's)."""

MIN_RELAXATION = 0.05
"""Smallest under-relaxation factor Aitken's rule may choose in the iterated exchange."""


def exchange_vector(state: dict[str, np.ndarray], pressure_scale: float) -> np.ndarray:
    """An FV state's velocities and pressure over ``pressure_scale`` (rho0 times a speed),
    one vector: the iterated exchange's residual. The pressure enters because the loop
    lives in it: a small change of the fringe velocity moves the FV pressure by the whole
    FV region's inertia."""
    parts = []
    for key, value in sorted(state.items()):
        if key.endswith(".u") or key.endswith(".v"):
            parts.append(value.ravel())
        elif key.endswith(".p"):
            parts.append(value.ravel() / pressure_scale)
    return np.concatenate(parts)


def predicted_state(start: dict[str, np.ndarray], dt: float, dt_old: float | None) -> dict[str, np.ndarray]:
    """The FV field at t^{n+1} the first pass's ghosts read: the velocities extrapolated
    linearly from t^{n-1}, t^n (``<block>.u_old`` at ``dt_old`` before), the step pressure held
    (``GhostView`` in :mod:`hybrid.coupling.sph_fv`); held where there is no earlier step."""
    ratio = 0.0 if not dt_old else dt / dt_old
    out = {}
    for key, value in start.items():
        if key.endswith(".u") or key.endswith(".v"):
            old = start.get(key + "_old")
            out[key] = value if old is None else value + ratio * (value - old)
        elif key.endswith(".p"):
            out[key] = value
    return out


def aitken_factor(omega: float, residual: np.ndarray, new_residual: np.ndarray) -> float:
    """Aitken's next relaxation factor from two successive residuals, within
    [``MIN_RELAXATION``, 1] (the last factor kept where the residual did not change)."""
    change = new_residual - residual
    denominator = float(change @ change)
    if denominator <= 0:
        return omega
    return float(np.clip(-omega * float(residual @ change) / denominator, MIN_RELAXATION, 1.0))


ACCELERATIONS = ("aitken", "iqn-ils")
"""How the iterated exchange chooses its next FV iterate: Aitken's scalar under-relaxation,
or the interface quasi-Newton step with a least-squares inverse Jacobian (:class:`QuasiNewton`)."""

QUASI_NEWTON_REUSE = 8
"""Past FV steps whose secant pairs the quasi-Newton step reuses: the coupled loop changes
slowly from step to step, so its Jacobian does too."""

QUASI_NEWTON_FILTER = 1e-2
"""A secant column whose part orthogonal to the newer columns (Gram-Schmidt, newest first)
is below this fraction of its norm is dropped: near-dependent columns make the least-squares
problem ill-conditioned."""

QUASI_NEWTON_MAX_COLUMNS = 24


COUPLING_NORMS = ("max", "rms")
"""How the iterated exchange sizes its residual against the tolerance: its largest entry
over the whole FV field, or its root mean square over the entries the SPH read in the pass
(:class:`ReadEntries`), the interface data, as partitioned codes measure their coupling
residual (preCICE's convergence measures take its L2 norm). The largest entry sits next to
the SPH fringe, where the particles' noise lives (docs/decisions.md, "The exchange's
residual over the entries the SPH reads")."""

READ_MARGIN = 2
"""Entries on each side of a sampled point's cell that count as read: the biquadratic stencil
reaches one past the nearest entry, the bilinear fallback one past the cell's corner."""


class ReadEntries:
    """The FV state's entries the SPH read during a pass: every point the ghosts sampled
    (:meth:`record`), marked on each block's u, v and p arrays with :data:`READ_MARGIN`
    entries around it (:attr:`marks`); :meth:`mask` gives them in :func:`exchange_vector`'s
    order. A sample marks only its cell, since the ghosts are sampled at every stage of every
    sub-step; the stencil around the cells is spread once per pass, when the mask is read."""

    def __init__(self, blocks) -> None:
        self.blocks = {block.name: block for block in blocks}
        self.clear()

    def clear(self) -> None:
        # padded so that a point just off the block still marks the entries its stencil reaches
        pad = READ_MARGIN + 1
        self.cells = {(name, kind): np.zeros(tuple(n + 2 * pad for n in block.array_shape(kind)), dtype=bool)
                      for name, block in self.blocks.items() for kind in ("u", "v", "p")}
        self.count = 0

    def record(self, x: np.ndarray, y: np.ndarray) -> None:
        x, y = np.ravel(np.asarray(x, dtype=float)), np.ravel(np.asarray(y, dtype=float))
        self.count += x.size
        pad = READ_MARGIN + 1
        for (name, kind), cells in self.cells.items():
            block = self.blocks[name]
            a, b = block.index_offsets(kind)
            i = np.floor((x - block.x0) / block.dx + a).astype(np.int64) + pad
            j = np.floor((y - block.y0) / block.dy + b).astype(np.int64) + pad
            inside = (j >= 0) & (j < cells.shape[0]) & (i >= 0) & (i < cells.shape[1])
            cells[j[inside], i[inside]] = True

    @property
    def marks(self) -> dict[tuple[str, str], np.ndarray]:
        """Per (block, kind): the entries within the stencil, ``-READ_MARGIN`` to
        ``READ_MARGIN + 1`` entries along each axis, of a sampled point's cell."""
        pad = READ_MARGIN + 1
        out = {}
        for key, cells in self.cells.items():
            rows, columns = cells.shape[0] - 2 * pad, cells.shape[1] - 2 * pad
            marks = np.zeros((rows, columns), dtype=bool)
            for dj in range(-READ_MARGIN, READ_MARGIN + 2):
                for di in range(-READ_MARGIN, READ_MARGIN + 2):
                    marks |= cells[pad - dj:pad - dj + rows, pad - di:pad - di + columns]
            out[key] = marks
        return out

    def mask(self, state: dict[str, np.ndarray]) -> np.ndarray:
        marks = self.marks
        return np.concatenate([marks[(key[:-2], key[-1])].ravel() for key in sorted(state)
                               if key.endswith((".u", ".v", ".p"))])


def residual_size(residual: np.ndarray, norm: str, read: np.ndarray | None = None) -> float:
    """The size of a scaled residual vector the tolerance is held against: its largest entry
    (``"max"``) or the root mean square of the ``read`` entries (``"rms"``, 0 if none were
    read: the SPH then did not depend on the FV field)."""
    if norm == "max":
        return float(np.max(np.abs(residual))) if residual.size else 0.0
    if norm != "rms":
        raise ValueError(f"coupling_norm={norm!r} must be one of {COUPLING_NORMS}")
    part = residual if read is None else residual[read]
    return float(np.sqrt(np.mean(part * part))) if part.size else 0.0


def check_exchange_options(iterations: int, tolerance: float, acceleration: str, reuse: int,
                           norm: str = "max") -> None:
    """ValueError naming the option unless the passes are an integer in [1, 100], the
    tolerance in (0, 1), the acceleration one of :data:`ACCELERATIONS`, the reused steps
    an integer in [0, 100] and the norm one of :data:`COUPLING_NORMS`."""
    if isinstance(iterations, bool) or int(iterations) != iterations or not 1 <= iterations <= 100:
        raise ValueError(f"coupling_iterations={iterations!r} must be an integer in [1, 100]")
    if not (math.isfinite(tolerance) and 0 < tolerance < 1):
        raise ValueError(f"coupling_tolerance={tolerance!r} must be in (0, 1)")
    if acceleration not in ACCELERATIONS:
        raise ValueError(f"coupling_acceleration={acceleration!r} must be one of {ACCELERATIONS}")
    if isinstance(reuse, bool) or int(reuse) != reuse or not 0 <= reuse <= 100:
        raise ValueError(f"coupling_reuse={reuse!r} must be an integer in [0, 100]")
    if norm not in COUPLING_NORMS:
        raise ValueError(f"coupling_norm={norm!r} must be one of {COUPLING_NORMS}")


def exchange_weights(state: dict[str, np.ndarray], pressure_scale: float) -> np.ndarray:
    """The weights that turn the raw ``exchange_vector(state, 1)`` into the scaled one: 1 on
    the velocities, ``1 / pressure_scale`` on the pressure."""
    parts = []
    for key, value in sorted(state.items()):
        if key.endswith(".u") or key.endswith(".v"):
            parts.append(np.ones(value.size))
        elif key.endswith(".p"):
            parts.append(np.full(value.size, 1.0 / pressure_scale))
    return np.concatenate(parts)


def with_exchange_vector(template: dict[str, np.ndarray], vector: np.ndarray) -> dict[str, np.ndarray]:
    """A copy of ``template`` whose velocities and pressure are the raw ``vector`` (the
    inverse of ``exchange_vector(template, 1)``)."""
    keys = [key for key in sorted(template) if key.endswith((".u", ".v", ".p"))]
    size = sum(template[key].size for key in keys)
    if vector.size != size:
        raise ValueError(f"with_exchange_vector: vector of {vector.size} entries, the state has {size}")
    out = {key: value.copy() for key, value in template.items()}
    start = 0
    for key in keys:
        shape = template[key].shape
        out[key] = np.array(vector[start:start + template[key].size], dtype=float).reshape(shape)
        start += template[key].size
    return out


class QuasiNewton:
    """The interface quasi-Newton step of the iterated exchange, IQN-ILS (Degroote, Bathe &
    Vierendeels, Comput. Struct. 87 (2009) 793; the reuse of past steps' secant pairs as in
    Degroote & Vierendeels, Comput. Methods Appl. Mech. Engrg. 200 (2011)).

    The exchange is a fixed point ``x = F(x)`` of the FV iterate ``x`` the SPH reads (its
    velocities and pressure at t^{n+1}). Each pass gives ``F(x^k)`` and the residual ``r^k =
    F(x^k) - x^k``; the differences of successive residuals (``V``, weighted) and of successive
    outputs (``W``) sample the inverse Jacobian. The next iterate is ``F(x^k) + W a`` with
    ``a`` minimising ``|V a + r^k|``: Newton's step on the span of the columns, a plain
    substitution where there are none. Columns of the last ``reuse`` steps join the step's own,
    so a slowly changing loop starts each step already knowing its stiff directions."""

    def __init__(self, reuse: int = QUASI_NEWTON_REUSE, filter_limit: float = QUASI_NEWTON_FILTER,
                 max_columns: int = QUASI_NEWTON_MAX_COLUMNS) -> None:
        if isinstance(reuse, bool) or int(reuse) != reuse or not 0 <= reuse <= 100:
            raise ValueError(f"reuse={reuse!r} must be an integer in [0, 100]")
        if not (math.isfinite(filter_limit) and 0 <= filter_limit < 1):
            raise ValueError(f"filter_limit={filter_limit!r} must be in [0, 1)")
        if isinstance(max_columns, bool) or int(max_columns) != max_columns or max_columns < 1:
            raise ValueError(f"max_columns={max_columns!r} must be an integer >= 1")
        self.reuse, self.filter_limit, self.max_columns = int(reuse), float(filter_limit), int(max_columns)
        self.past: list[tuple[np.ndarray, np.ndarray]] = []
        self.begin_step()

    def begin_step(self) -> None:
        """Forget the last step's passes (its columns stay in the reuse store)."""
        self.v: list[np.ndarray] = []
        self.w: list[np.ndarray] = []
        self.last: tuple[np.ndarray, np.ndarray] | None = None

    def end_step(self) -> None:
        """Keep the step's columns for the next ``reuse`` steps."""
        if self.v and self.reuse > 0:
            self.past.insert(0, (np.column_stack(self.v), np.column_stack(self.w)))
            del self.past[self.reuse:]
        self.begin_step()

    def export(self) -> dict[str, np.ndarray]:
        """The reuse store as arrays (``qn_v<i>``, ``qn_w<i>``, newest step first): a restart
        continues with the columns the uninterrupted run has."""
        out = {}
        for i, (v, w) in enumerate(self.past):
            out[f"qn_v{i}"], out[f"qn_w{i}"] = v.copy(), w.copy()
        return out

    def load(self, arrays: dict[str, np.ndarray]) -> None:
        """Restore what :meth:`export` gave (an empty store if nothing)."""
        self.past = [(np.array(arrays[f"qn_v{i}"], float), np.array(arrays[f"qn_w{i}"], float))
                     for i in range(len(arrays) // 2) if f"qn_v{i}" in arrays]
        self.begin_step()

    def next_input(self, x: np.ndarray, output: np.ndarray, weights: np.ndarray) -> np.ndarray:
        """The next iterate from the pass that read ``x`` and gave ``output`` (raw vectors;
        ``weights`` scale the residual's entries for the least squares)."""
        residual = (output - x) * weights
        if self.last is not None:
            self.v.insert(0, residual - self.last[0])
            self.w.insert(0, output - self.last[1])
        self.last = (residual, output)
        if any(v.shape[0] != x.size for v, _ in self.past):
            self.past = []  # the FV layout's vector changed: the old columns do not apply
        columns_v = self.v + [c for v, _ in self.past for c in v.T]
        columns_w = self.w + [c for _, w in self.past for c in w.T]
        if not columns_v:
            return output.copy()
        v, w = self._filtered(columns_v[:self.max_columns], columns_w[:self.max_columns])
        if v.shape[1] == 0:
            return output.copy()
        q, r = np.linalg.qr(v)
        coefficients = np.linalg.solve(r, -(q.T @ residual))
        return output + w @ coefficients

    def _filtered(self, columns_v: list[np.ndarray], columns_w: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """The columns with the near-dependent ones dropped (:data:`QUASI_NEWTON_FILTER`),
        newest kept first."""
        kept_v, kept_w, basis = [], [], []
        for cv, cw in zip(columns_v, columns_w):
            norm = float(np.linalg.norm(cv))
            if norm == 0.0:
                continue
            part = cv.copy()
            for b in basis:
                part -= (b @ part) * b
            rest = float(np.linalg.norm(part))
            if rest <= self.filter_limit * norm:
                continue
            basis.append(part / rest)
            kept_v.append(cv)
            kept_w.append(cw)
        if not kept_v:
            return np.zeros((columns_v[0].size, 0)), np.zeros((columns_w[0].size, 0))
        return np.column_stack(kept_v), np.column_stack(kept_w)
