"""Values of a layout at arbitrary points and times: bilinear in space from the finest block
that covers a point, linear in time between (or ahead of) the last two time levels."""
from __future__ import annotations

import numpy as np

from hybrid.protocol import FieldSample
from hybrid.fv import stencil_kernels as sk
from hybrid.fv.block_runtime import BlockRuntime
from hybrid.fv.kinds import CELL_ACTIVE, CELL_EXTERNAL, CELL_FRINGE
from hybrid.fv.stencils import WEIGHT_EPS, bilinear_stencil, wrap_into_block

_EMPTY_2D = np.empty((0, 0))

EXTRAPOLATION_STEPS = 1.5
"""How far ahead of its current time the layout may be sampled, in units of the longer of
its last step and ``max_dt``: a coupled SPH domain sub-cycles through the next FV step
against the extrapolated field, and that step may be longer than the last one (a caller
landing on an output time takes a short step, then a full one)."""


def extrapolation_horizon(time: float, time_old: float | None, max_dt: float | None) -> float:
    """The latest time a layout may be sampled at: ``EXTRAPOLATION_STEPS`` times the longer
    of its last step and ``max_dt`` ahead (any time before its first step)."""
    if time_old is None:
        return float("inf")
    return time + EXTRAPOLATION_STEPS * max(time - time_old, max_dt or 0.0)


def time_weight(t: float, time: float, time_old: float | None, max_dt: float | None) -> float:
    """Weight theta of the current level in ``theta now + (1 - theta) old`` at time t."""
    if time_old is None:
        return 1.0
    theta = (t - time_old) / (time - time_old)
    horizon = extrapolation_horizon(time, time_old, max_dt)
    if theta < -1e-9 or t > time + (horizon - time) * (1.0 + 1e-9):
        raise ValueError(f"t = {t} outside [{time_old}, {horizon}] (previous step "
                         f"to {EXTRAPOLATION_STEPS} times the longer of the last step and max_dt ahead)")
    return theta


def usable_mask(rt: BlockRuntime, comp: str) -> np.ndarray:
    """Entries of a block's ``comp`` array that hold a value (solved, boundary or fringe)."""
    if comp == "p":
        st = rt.topo.cells.status
        return (st == CELL_ACTIVE) | (st == CELL_FRINGE) | (st == CELL_EXTERNAL) | rt.topo.cells.owned
    fs = rt.topo.faces[comp]
    return fs.kind != 0


def time_arrays(rt: BlockRuntime, comp: str,
                step_pressure: bool = False) -> tuple[np.ndarray, np.ndarray | None]:
    """The current and previous arrays of u, v or the integer-level pressure (with
    ``step_pressure`` the half-step pressure of the last step alone)."""
    if comp == "u":
        return rt.u, rt.u_old
    if comp == "v":
        return rt.v, rt.v_old
    if step_pressure:
        return rt.p, None
    return rt.p_level, rt.p_level_old


def sample_blocks(runtime: list[BlockRuntime], finest_first: list[int], x: np.ndarray,
                  y: np.ndarray, shape: tuple[int, ...], velocity_theta: float,
                  pressure_theta: float, step_pressure: bool = False, order: int = 1) -> FieldSample:
    """p, u, v of shape ``shape`` at the flat points (x, y), with the time weights of the
    velocity and the pressure (see :meth:`~hybrid.fv.layout.FVLayout.sample`); ``order`` 2
    tries the biquadratic stencil in each block before the bilinear one."""
    out = {}
    wrapped = {}
    for comp in ("u", "v", "p"):
        theta = pressure_theta if comp == "p" else velocity_theta
        values = np.full(x.size, np.nan)
        done = np.zeros(x.size, dtype=bool)
        # first pass, compiled: the finest block whose own entries cover the stencil
        for k in finest_first:
            rows = np.flatnonzero(~done)
            if rows.size == 0:
                break
            rt = runtime[k]
            if k not in wrapped:
                wrapped[k] = wrap_into_block(rt.block, x, y)
            bx, by = wrapped[k]
            a, b = rt.block.index_offsets(comp)
            owned = rt.topo.cells.owned if comp == "p" else rt.topo.faces[comp].owned
            now, old = time_arrays(rt, comp, step_pressure)
            use_old = old is not None and theta != 1.0
            kernels = (sk.sample_owned_biquadratic, sk.sample_owned_bilinear) if order == 2 \
                else (sk.sample_owned_bilinear,)
            for kernel in kernels:
                if kernel is not kernels[0]:
                    rows = np.flatnonzero(~done)
                kernel(bx, by, rows, a - rt.block.x0 / rt.block.dx, b - rt.block.y0 / rt.block.dy,
                       1.0 / rt.block.dx, 1.0 / rt.block.dy, owned, now,
                       old if use_old else _EMPTY_2D, theta, WEIGHT_EPS, values, done)
        todo = ~done
        # second pass, for the few points next to block corners only reached through
        # fringe values: entries that hold no value drop out, the other weights are
        # renormalised (first order there)
        for k in finest_first:
            if not todo.any():
                break
            rt = runtime[k]
            rows = np.nonzero(todo)[0]
            inside, flat, weights = bilinear_stencil(rt.block, comp, x[rows], y[rows])
            usable = usable_mask(rt, comp).ravel()[flat]
            weights = np.where(usable, weights, 0.0)
            total = weights.sum(axis=1)
            ok = inside & (total >= 0.5)
            weights = weights / np.where(total > 0, total, 1.0)[:, None]
            if not ok.any():
                continue
            now, old = time_arrays(rt, comp, step_pressure)
            sel = rows[ok]
            vals = np.empty(sel.size)
            sk.gather_weighted(now.ravel(), flat[ok], weights[ok], vals)
            if old is not None and theta != 1.0:
                prev = np.empty(sel.size)
                sk.gather_weighted(old.ravel(), flat[ok], weights[ok], prev)
                vals = theta * vals + (1.0 - theta) * prev
            values[sel] = vals
            todo[sel] = False
        if todo.any():
            first = int(np.nonzero(todo)[0][0])
            raise ValueError(f"sample: {int(todo.sum())} points outside every block "
                             f"(first at ({x[first]:.6g}, {y[first]:.6g}))")
        out[comp] = values.reshape(shape)
    return FieldSample(p=out["p"], u=out["u"], v=out["v"])
