"""Chimera coupling of overlapping blocks: fringe values interpolated from donor blocks, the
Schwarz (Gauss-Seidel, coarsest first) iteration of a step, and the pressure levels of the
blocks (each finer block follows its coarser donors or its external source)."""
from __future__ import annotations

import logging
import math
from typing import Callable

import numpy as np

from hybrid.fv import stencil_kernels as sk
from hybrid.fv.block_runtime import BlockRuntime, apply_reflections, fill_pressure_ghosts
from hybrid.fv.diagnostics import composite_mean
from hybrid.timing import StageTimers

logger = logging.getLogger(__name__)


class ChimeraCoupling:
    """The exchanges between the blocks of one built layout.

    ``runtime`` are the blocks' runtimes; a block of higher topology priority (finer) is
    a donor of lower ones where they overlap and samples there first.
    """

    def __init__(self, runtime: list[BlockRuntime], schwarz_tol: float,
                 max_schwarz_iterations: int) -> None:
        self.runtime = runtime
        self.schwarz_tol = schwarz_tol
        self.max_schwarz_iterations = max_schwarz_iterations
        self.finest_first = sorted(range(len(runtime)), key=lambda k: -runtime[k].topo.priority)
        self.coarsest_first = self.finest_first[::-1]

    def interpolate(self, rt: BlockRuntime, comp: str, arrays: str) -> np.ndarray:
        """Values of a receiver's fringe entries from the donors' ``arrays`` (new or current)."""
        fs_flat = rt.topo.faces[comp].fringe_flat if comp != "p" else rt.topo.cells.fringe_flat
        values = np.zeros(fs_flat.size)
        for group in rt.topo.donors[comp]:
            donor = self.runtime[group.donor]
            src = getattr(donor, {"u": "u", "v": "v", "p": "p"}[comp] + arrays)
            out = np.empty(group.receiver_rows.size)
            sk.gather_weighted(src.ravel(), group.flat, group.weights, out)
            values[group.receiver_rows] = out
        return values

    def exchange(self, t: float) -> None:
        """Fringe values of every block's current arrays from its donors, then its ghosts."""
        for rt in self.runtime:
            for comp, arr in (("u", rt.u), ("v", rt.v), ("p", rt.p)):
                flat_idx = rt.topo.faces[comp].fringe_flat if comp != "p" else rt.topo.cells.fringe_flat
                if flat_idx.size:
                    arr.ravel()[flat_idx] = self.interpolate(rt, comp, "")
            for comp, arr in (("u", rt.u), ("v", rt.v)):
                apply_reflections(rt, comp, arr, t)
            fill_pressure_ghosts(rt, rt.p, rt.external_old.get("p"))

    def iterate(self, solve_block: Callable[[BlockRuntime], None], stats: dict,
                timers: StageTimers) -> None:
        """Solve the blocks in turn (coarsest first) until no fringe value changes by more
        than ``schwarz_tol`` times the largest speed; ``solve_block`` advances one block
        with its current fringe. Writes the iteration count and last change into ``stats``."""
        speed = max(max(float(np.abs(rt.u).max()), float(np.abs(rt.v).max())) for rt in self.runtime)
        tol = self.schwarz_tol * max(speed, 1e-300)
        chimera = any(rt.topo.has_chimera for rt in self.runtime)
        change = 0.0
        for iteration in range(self.max_schwarz_iterations + 1):
            change = 0.0
            for k in self.coarsest_first:
                rt = self.runtime[k]
                with timers.stage("exchange"):
                    new_fringe = {c: self.interpolate(rt, c, "_new") for c in ("u", "v")}
                    if rt.fringe:
                        block_change = max((float(np.abs(new_fringe[c] - rt.fringe[c]).max())
                                            if new_fringe[c].size else 0.0) for c in ("u", "v"))
                    else:
                        block_change = math.inf if rt.topo.has_chimera else 0.0
                change = max(change, block_change)
                if rt.fringe and block_change <= tol:
                    continue
                rt.fringe = new_fringe
                solve_block(rt)
            stats["schwarz_iterations"] = iteration
            if not chimera or change <= tol:
                break
        else:
            logger.warning("chimera iteration: fringe change %.3e above tol %.3e after %d iterations",
                           change, tol, self.max_schwarz_iterations)
        stats["schwarz_change"] = change / max(speed, 1e-300) if chimera else 0.0

    def settle_pressure(self, pressure_gauge: float) -> None:
        """Bring the new pressures of all blocks to one level: ghosts, each block matched to
        its coarser donors or external source, the layout's gauge (unless a block follows
        an external source or has an outflow), the external cells of blocks that keep
        their own level, then the fringe cells from their donors."""
        # ghosts first: level matching and the fringe read donors' wall ghosts
        external_p = {}
        for k, rt in enumerate(self.runtime):
            if rt.topo.cells.external_flat.size:
                external_p[k] = 0.5 * (rt.external_old["p"] + rt.external_new["p"])
            fill_pressure_ghosts(rt, rt.p_new, external_p.get(k))
        self.match_pressure_levels(external_p)
        fixed_level = any(rt.topo.follows_external_level or rt.topo.cells.has_outflow for rt in self.runtime)
        if not fixed_level and len(self.runtime) > 1:
            shift = pressure_gauge - composite_mean(self.runtime, "p_new")
            for k, rt in enumerate(self.runtime):
                rt.p_new.ravel()[rt.topo.cells.active_flat] += shift
                fill_pressure_ghosts(rt, rt.p_new, external_p.get(k))
        self.lift_external_pressure(external_p)
        for k, rt in enumerate(self.runtime):
            if rt.topo.cells.fringe_flat.size:
                rt.p_new.ravel()[rt.topo.cells.fringe_flat] = self.interpolate(rt, "p", "_new")
            fill_pressure_ghosts(rt, rt.p_new, external_p.get(k))

    def lift_external_pressure(self, external_p: dict[int, np.ndarray]) -> None:
        """Bring the external cells' pressure of each block that keeps its own level to
        that level, and every region of a block with no level of its own to the source's.

        A block that keeps its own level takes it from its grounded regions (an outflow
        sets it; with none grounded, from its region with the most matching cells): the
        source's mean offset over their matching cells is taken out of the external cells,
        so the pressure next to the fringe carries the source's gradient, not its level. A
        block that follows the source keeps the source's level (offset zero). A floating
        region (no outflow) that borders the source, e.g. the channel upstream of an SPH
        strip across it, has only the gauge of its Poisson solve; it is shifted to the
        (lifted) source over its own matching cells, so its pressure joins the source's
        without a jump (see docs/decisions.md, "A floating FV region takes its level from
        the source it borders")."""
        for k, rt in enumerate(self.runtime):
            cells = rt.topo.cells
            if k not in external_p or not cells.match_flat.size or "match" not in rt.external_new:
                continue
            sums, counts = _external_offsets_by_region(rt)
            reference = cells.grounded & (counts > 0)
            if rt.topo.follows_external_level:
                offset = 0.0
            else:
                if not reference.any():
                    reference = np.arange(counts.size) == int(np.argmax(counts))
                offset = float(sums[reference].sum() / counts[reference].sum())
                external_p[k] = external_p[k] - offset
            joining = ~reference & (counts > 0)
            if rt.topo.follows_external_level and not cells.has_outflow and np.count_nonzero(counts) == 1:
                joining[:] = False  # match_pressure_levels has brought its one bordering region there
            if joining.any():
                shift = np.where(joining, sums / np.maximum(counts, 1.0) - offset, 0.0)
                rt.p_new.ravel()[cells.active_flat] += shift[cells.component]
                # a finer block's fringe reads these ghosts
                fill_pressure_ghosts(rt, rt.p_new, external_p[k])

    def match_pressure_levels(self, external_p: dict[int, np.ndarray]) -> None:
        """Shift each block's pressure to the level of its coarser donors or external source
        (coarsest first, so every donor is final when a finer block reads it). A block
        with an outflow side keeps the level its outflow pressure sets."""
        for k in self.coarsest_first:
            rt = self.runtime[k]
            cells = rt.topo.cells
            if cells.has_outflow:
                continue
            match = cells.match_flat
            if rt.topo.follows_external_level and match.size and "match" in rt.external_new:
                shift = _external_offset(rt)
            elif rt.topo.match_donors:
                diffs = []
                for group in rt.topo.match_donors:
                    donor = self.runtime[group.donor]
                    out = np.empty(group.receiver_rows.size)
                    sk.gather_weighted(donor.p_new.ravel(), group.flat, group.weights, out)
                    diffs.append(out - rt.p_new.ravel()[match[group.receiver_rows]])
                shift = float(np.mean(np.concatenate(diffs)))
            else:
                continue
            rt.p_new.ravel()[cells.active_flat] += shift
            fill_pressure_ghosts(rt, rt.p_new, external_p.get(k))


def _external_offset(rt) -> float:
    """The external source's pressure level over the block's, the mean difference on the
    cells matching the levels (the source at the step's middle)."""
    sums, counts = _external_offsets_by_region(rt)
    return float(sums.sum() / counts.sum())


def _external_offsets_by_region(rt) -> tuple[np.ndarray, np.ndarray]:
    """Per connected region of the block: the sum of the source's pressure over the block's
    on the region's matching cells (the source at the step's middle), and their count."""
    cells = rt.topo.cells
    reference = 0.5 * (rt.external_old["match"] + rt.external_new["match"])
    difference = reference - rt.p_new.ravel()[cells.match_flat]
    region = cells.component[cells.active_number[cells.match_flat]]
    sums = np.bincount(region, weights=difference, minlength=cells.n_components)
    counts = np.bincount(region, minlength=cells.n_components).astype(float)
    return sums, counts
