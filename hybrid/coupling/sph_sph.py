"""Two SPH domains coupled both ways through interface bands, the finer one sub-cycled.

Each domain's interface bands (:class:`~hybrid.interfaces.bands.InterfaceBands`) take
their ghost values from the other domain through an
:class:`~hybrid.coupling.sph_domain.SPHDomainSolution` (first-order MLS of the donor's
FLUID particles, linear in time between two captured levels). The domains' fluid regions
meet at the interface lines and do not overlap; each band lies in the other's fluid.

Order of operations of one coupled step ``t^n -> t^{n+1} = t^n + dt`` (:meth:`CoupledSPH.step`):

1. both domains are captured at ``t^n`` (already done at the end of the previous step;
   done here only at the start and after :meth:`~CoupledSPH.load_state`);
2. the number of fine sub-steps ``m = ceil(dt / fine.stable_dt())`` is fixed (at ``t^n``);
3. the coarse domain advances to ``t^{n+1}`` in one RK4 step; at each stage its ghosts
   sample the fine field extrapolated linearly in time from its levels ``t^{n-1}`` and
   ``t^n`` (``extrapolate_fine=True``, the default; in the first step, with one level, and
   with ``extrapolate_fine=False`` the fine field frozen at ``t^n``);
4. the coarse domain is captured at ``t^{n+1}``;
5. the fine domain advances to ``t^{n+1}`` in ``m`` steps of ``dt / m``; its ghosts sample
   the coarse field interpolated linearly in time between ``t^n`` and ``t^{n+1}``;
6. the fine domain is captured at ``t^{n+1}``.

With equal resolutions ``m = 1`` (no sub-cycling) and the two domains differ only in the
order in which they advance. ``stable_dt()`` is the coarse domain's.

Why extrapolate: the coarse step is the one that runs ahead of its donor. Read frozen at
``t^n``, the fine field lags by up to one coarse step, a first-order error in time that
shows as extra damping of the standing wave. The extrapolation makes that lag second order
(see docs/decisions.md, "Two SPH domains: the coarse step extrapolates the fine field").

Restart: :meth:`~CoupledSPH.state_arrays` holds every particle array of both domains
(prefixed ``<name>.``), each domain's step count and the fine domain's captured levels
(``coupling.fine.level<k>.*``: the extrapolation reads the one at ``t^{n-1}``);
:meth:`~CoupledSPH.load_state` restores them and captures both domains at the restored
time, which rebuilds exactly the levels an uninterrupted run would use next (the coarse
level at ``t^{n-1}`` is not read again).
"""
from __future__ import annotations

import logging
import math
from typing import Any, Sequence

import numpy as np

from hybrid.coupling.substeps import substeps_within
from hybrid.protocol import GridOutput, ParticleOutput, Watched
from hybrid.coupling.sph_domain import SPHDomainSolution
from hybrid.timing import StageTimers

logger = logging.getLogger(__name__)

COMBINED_SUMS = ("kinetic_energy", "enstrophy", "mass", "momentum_x", "momentum_y", "n_fluid")

DEFAULT_REFIT_SHIFT = 0.02
"""Ghosts within 0.02 h of where a level's MLS fit was made reuse it, moved by its gradient
(:class:`~hybrid.coupling.sph_domain.SPHDomainSolution`). An RK4 step moves a ghost by
``|u| dt``, about ``Ma CFL h``: the fit serves a step's stages and, while the ghosts are
slow, the next sub-steps; a band's packing moves ghosts farther and gets a new fit. The
transverse noise grows with the shift once packing moves are reused (see
docs/decisions.md, "Ghosts reuse a donor's MLS fit while they have moved less than
0.02 h")."""


class CoupledSPH:
    """A coarse and a fine SPH domain advanced together (the ``Model`` protocol).

    ``coarse_bands`` / ``fine_bands``: the interface bands attached to each domain; the
    interfaces listed in ``coarse_interfaces`` / ``fine_interfaces`` (indices into the
    bands' interfaces, default all) are switched to read the other domain. ``names`` prefix
    the per-domain diagnostics, state arrays and outputs. ``max_substeps`` bounds the fine
    sub-steps per coarse step (a larger need raises ``ValueError`` before the step starts).
    ``extrapolate_fine``: how the coarse step reads the fine field (module docstring).
    ``mls_order`` and ``refit_shift`` go to both domains'
    :class:`~hybrid.coupling.sph_domain.SPHDomainSolution` (``refit_shift`` 0: a new MLS fit
    at every RK stage of every sub-step).
    """

    def __init__(
        self,
        coarse,
        fine,
        coarse_bands,
        fine_bands,
        *,
        coarse_interfaces: Sequence[int] | None = None,
        fine_interfaces: Sequence[int] | None = None,
        names: tuple[str, str] = ("coarse", "fine"),
        max_substeps: int = 256,
        extrapolate_fine: bool = True,
        mls_order: int = 1,
        refit_shift: float = DEFAULT_REFIT_SHIFT,
    ) -> None:
        if coarse is fine:
            raise ValueError("coarse and fine must be two different SPH domains")
        for label, model in (("coarse", coarse), ("fine", fine)):
            if not (hasattr(model, "particles") and hasattr(model, "params")):
                raise ValueError(f"{label} must be an SPHModel, got {type(model).__name__}")
        for label, bands, model in (("coarse_bands", coarse_bands, coarse),
                                    ("fine_bands", fine_bands, fine)):
            if bands is None or not hasattr(bands, "interfaces"):
                raise ValueError(f"{label} must be the InterfaceBands attached to the {label[:-6]} "
                                 f"domain, got {type(bands).__name__}")
            if bands not in model.boundaries:
                raise ValueError(f"{label} is not attached to the {label[:-6]} domain")
        if len(names) != 2 or names[0] == names[1] or not all(isinstance(n, str) and n for n in names):
            raise ValueError(f"names={names!r} must be two different non-empty strings")
        if not (isinstance(max_substeps, (int, np.integer)) and max_substeps >= 1):
            raise ValueError(f"max_substeps={max_substeps!r} must be an integer >= 1")
        if coarse.time != fine.time:
            raise ValueError(f"the domains start at different times: coarse t={coarse.time}, "
                             f"fine t={fine.time}")
        self.coarse = coarse
        self.fine = fine
        self.coarse_bands = coarse_bands
        self.fine_bands = fine_bands
        self.names = (str(names[0]), str(names[1]))
        self.max_substeps = int(max_substeps)
        self.time = float(coarse.time)
        self.step_count = 0
        self.timers = StageTimers()
        self.last_substeps = 0
        self.coarse_solution = SPHDomainSolution(coarse, capture_now=False, mls_order=mls_order,
                                                 refit_shift=refit_shift)
        self.fine_solution = SPHDomainSolution(fine, capture_now=False,
                                               extrapolate=bool(extrapolate_fine), mls_order=mls_order,
                                               refit_shift=refit_shift)
        self.mls_order = self.coarse_solution.mls_order
        self.coarse_links = self._connect(coarse_bands, coarse_interfaces, self.fine_solution,
                                          "coarse_interfaces")
        self.fine_links = self._connect(fine_bands, fine_interfaces, self.coarse_solution,
                                        "fine_interfaces")
        self._capture_both()
        # the ghosts were initialised from whatever their bands carried at set-up
        coarse_bands.set_external_values(coarse, self.time)
        fine_bands.set_external_values(fine, self.time)

    @staticmethod
    def _connect(bands, indices: Sequence[int] | None, source: SPHDomainSolution,
                 label: str) -> list[int]:
        count = len(bands.interfaces)
        chosen = list(range(count)) if indices is None else [int(i) for i in indices]
        if not chosen:
            raise ValueError(f"{label} is empty; couple at least one interface")
        for i in chosen:
            if not 0 <= i < count:
                raise ValueError(f"{label} has index {i}; allowed 0..{count - 1}")
        for i in chosen:
            bands.interfaces[i].source = source
        return chosen

    def _capture_both(self) -> None:
        with self.timers.stage("capture"):
            self.coarse_solution.capture()
            self.fine_solution.capture()

    @property
    def domains(self) -> tuple[tuple[str, Any], tuple[str, Any]]:
        return (self.names[0], self.coarse), (self.names[1], self.fine)

    # -- time stepping ---------------------------------------------------------------------
    def stable_dt(self) -> float:
        """The coarse domain's stable step (the fine one sub-cycles inside it)."""
        return self.coarse.stable_dt()

    def substeps_for(self, dt: float) -> int:
        """Fine sub-steps needed inside a coarse step dt at the current fine state."""
        return substeps_within(dt, self.fine.stable_dt())

    def step(self, dt: float) -> None:
        """One coupled step (order of operations in the module docstring)."""
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt={dt} must be a finite number > 0")
        if (self.coarse_solution.times[-1:] != (self.time,)
                or self.fine_solution.times[-1:] != (self.time,)):
            self._capture_both()
        substeps = self.substeps_for(dt)
        if substeps > self.max_substeps:
            raise ValueError(f"dt={dt} needs {substeps} fine sub-steps (fine stable dt "
                             f"{self.fine.stable_dt():.6g}), more than max_substeps={self.max_substeps}")
        t_start = self.time
        t_end = t_start + dt
        with self.timers.stage(f"{self.names[0]}_step"):
            self.coarse.step(dt)
        self.coarse.time = t_end
        with self.timers.stage("capture"):
            self.coarse_solution.capture()
        with self.timers.stage(f"{self.names[1]}_step"):
            for k in range(substeps):
                target = t_end if k == substeps - 1 else t_start + (k + 1) * dt / substeps
                self.fine.step(target - self.fine.time)
                self.fine.time = target
        with self.timers.stage("capture"):
            self.fine_solution.capture()
        self.time = t_end
        self.step_count += 1
        self.last_substeps = substeps

    # -- diagnostics and output ------------------------------------------------------------
    def diagnostics(self) -> dict[str, float]:
        """Per-domain diagnostics (prefixed ``<name>.``) and the combined ones.

        Combined: sums of kinetic energy, enstrophy, mass, momentum and fluid count over the
        two domains (their fluid particles do not overlap), the larger max speed, and the
        fine sub-steps of the last step.
        """
        out: dict[str, float] = {"time": self.time}
        per_domain = {name: model.diagnostics() for name, model in self.domains}
        for key in COMBINED_SUMS:
            out[key] = float(sum(d.get(key, 0.0) for d in per_domain.values()))
        out["max_speed"] = float(max(d.get("max_speed", 0.0) for d in per_domain.values()))
        out["substeps"] = float(self.last_substeps)
        for name, diagnostics in per_domain.items():
            for key, value in diagnostics.items():
                if key != "time":
                    out[f"{name}.{key}"] = value
        return out

    def watch(self) -> dict[str, Watched]:
        """Both domains' watched quantities (:meth:`SPHModel.watch`), prefixed ``<name>.``."""
        return {f"{name}.{key}": watched.prefixed(name)
                for name, model in self.domains for key, watched in model.watch().items()}

    def state_arrays(self) -> dict[str, np.ndarray]:
        arrays: dict[str, np.ndarray] = {}
        for name, model in self.domains:
            for key, value in model.state_arrays().items():
                arrays[f"{name}.{key}"] = value
            arrays[f"{name}.step_count"] = np.array([model.step_count], dtype=np.int64)
        for key, value in self.fine_solution.export_levels().items():
            arrays[f"coupling.fine.{key}"] = value
        return arrays

    def load_state(self, arrays: dict[str, np.ndarray], time: float, step_count: int) -> None:
        for name, model in self.domains:
            prefix = f"{name}."
            own = {key[len(prefix):]: value for key, value in arrays.items() if key.startswith(prefix)}
            if "step_count" not in own:
                raise ValueError(f"load_state: arrays lack {prefix}step_count (arrays of domain {name!r})")
            domain_steps = int(np.asarray(own.pop("step_count")).ravel()[0])
            model.load_state(own, time, domain_steps)
        self.time = float(time)
        self.step_count = int(step_count)
        prefix = "coupling.fine."
        self.coarse_solution.clear()
        self.fine_solution.import_levels({key[len(prefix):]: value for key, value in arrays.items()
                                          if key.startswith(prefix)})
        if self.fine_solution.levels and self.fine_solution.times[-1] > self.time:
            raise ValueError(f"load_state: the fine domain's levels reach t={self.fine_solution.times[-1]}, "
                             f"after the restored time {self.time}")
        self._capture_both()

    def parameters(self) -> dict[str, Any]:
        out: dict[str, Any] = {"model": "coupled_sph", "names": list(self.names),
                               "max_substeps": self.max_substeps,
                               "extrapolate_fine": self.fine_solution.extrapolate,
                               "mls_order": self.mls_order,
                               "refit_shift": self.coarse_solution.refit_shift}
        for (name, model), bands, links in ((self.domains[0], self.coarse_bands, self.coarse_links),
                                            (self.domains[1], self.fine_bands, self.fine_links)):
            out[name] = model.parameters()
            out[f"{name}_interfaces"] = [
                {"index": k, "name": interface.name, "band_width": float(interface.band_width),
                 "manage_filling": bool(interface.manage_filling),
                 "fill_threshold": float(interface.fill_threshold),
                 "vertices": interface.boundary.vertices.tolist(),
                 "coupled": k in links}
                for k, interface in enumerate(bands.interfaces)]
        return out

    def output_fields(self) -> dict[str, ParticleOutput | GridOutput]:
        out: dict[str, ParticleOutput | GridOutput] = {}
        for name, model in self.domains:
            for key, record in model.output_fields().items():
                out[name if key == "sph" else f"{name}.{key}"] = record
        return out

    def all_timers(self) -> StageTimers:
        """The coupling's own timers merged with each domain's (prefixed ``<name>.``)."""
        merged = StageTimers()
        merged.merge(self.timers)
        for name, model in self.domains:
            merged.merge(model.timers, prefix=f"{name}.")
        return merged
