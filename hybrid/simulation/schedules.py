"""When a callback fires: every N steps, every T of simulated time, every S seconds of wall time.

A schedule is asked ``due(sim)`` once after every completed step (and once at the initial
state of a fresh run). :class:`TimeInterval` also tells the runner its next actuation time so
that the time step is trimmed to land on it exactly (unless built with ``land=False``: then
it fires on the first step at or past each actuation time and leaves the steps alone).

Schedules that keep state (the index of the next actuation) expose ``state()`` and
``load_state()`` so a restarted run fires on exactly the same steps as an uninterrupted one.
"""
from __future__ import annotations

import math
import numbers
import time as _time
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

if TYPE_CHECKING:  # pragma: no cover
    from hybrid.simulation.runner import Simulation


def _require_positive_finite(name: str, value: float) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {value!r} must be a number > 0") from None
    if not math.isfinite(number) or number <= 0.0:
        raise ValueError(f"{name} = {value!r} is outside the allowed range (0, inf)")
    return number


@runtime_checkable
class Schedule(Protocol):
    """Anything with ``due(sim) -> bool``."""

    def due(self, sim: "Simulation") -> bool:
        ...


class IterationInterval:
    """Fires when ``(iteration - offset) % interval == 0`` (so at iteration 0 too)."""

    def __init__(self, interval: int, offset: int = 0) -> None:
        if isinstance(interval, bool) or not isinstance(interval, numbers.Integral) \
                or interval < 1:
            raise ValueError(
                f"IterationInterval interval = {interval!r} is outside the allowed range "
                "[1, inf) (an integer number of steps)")
        if isinstance(offset, bool) or not isinstance(offset, numbers.Integral) or offset < 0:
            raise ValueError(f"IterationInterval offset = {offset!r} is outside the allowed "
                             "range [0, inf) (an integer number of steps)")
        self.interval = int(interval)
        self.offset = int(offset)

    def due(self, sim: "Simulation") -> bool:
        return (sim.iteration - self.offset) % self.interval == 0

    def __repr__(self) -> str:
        return f"IterationInterval({self.interval})"


class TimeInterval:
    """Fires at simulated times ``start + k * interval`` (k = 0, 1, ...).

    The k-th actuation time is computed as ``start + k * interval`` rather than by adding
    intervals, so it does not drift over long runs. With ``land=False`` the runner does not
    trim its steps to these times: the schedule fires on the first step at or past each
    (sampling that must not change the step sequence).
    """

    def __init__(self, interval: float, start: float = 0.0, land: bool = True) -> None:
        self.interval = _require_positive_finite("TimeInterval interval", interval)
        if not math.isfinite(float(start)):
            raise ValueError(f"TimeInterval start = {start!r} must be finite")
        self.start = float(start)
        self.land = bool(land)
        self.next_index: int | None = None

    def actuation_time(self, index: int) -> float:
        return self.start + index * self.interval

    def _first_index_after(self, t: float, tolerance: float) -> int:
        """Smallest k with actuation_time(k) > t + tolerance."""
        k = max(0, math.floor((t - self.start) / self.interval))
        while self.actuation_time(k) <= t + tolerance:
            k += 1
        while k > 0 and self.actuation_time(k - 1) > t + tolerance:
            k -= 1
        return k

    def initialize(self, t: float, tolerance: float) -> None:
        """Set the first actuation at or after ``t`` (used when a fresh run starts)."""
        k = self._first_index_after(t, tolerance)
        if k > 0 and abs(self.actuation_time(k - 1) - t) <= tolerance:
            k -= 1
        self.next_index = k

    def skip_past(self, t: float, tolerance: float) -> None:
        """Make the next actuation the first one strictly after ``t``."""
        self.next_index = self._first_index_after(t, tolerance)

    def next_time(self, sim: "Simulation") -> float:
        """Next simulated time at which this schedule fires."""
        if self.next_index is None:
            self.initialize(sim.time, sim.time_tolerance())
        assert self.next_index is not None
        return self.actuation_time(self.next_index)

    def due(self, sim: "Simulation") -> bool:
        tolerance = sim.time_tolerance()
        if sim.time >= self.next_time(sim) - tolerance:
            self.next_index = self._first_index_after(sim.time, tolerance)
            return True
        return False

    def state(self) -> dict[str, Any]:
        return {"next_index": self.next_index}

    def load_state(self, state: dict[str, Any]) -> None:
        self.next_index = state.get("next_index")

    def __repr__(self) -> str:
        landing = "" if self.land else ", land=False"
        return f"TimeInterval({self.interval!r}{landing})"


class WallTimeInterval:
    """Fires when at least ``interval`` seconds of wall time passed since it last fired
    (or since the run started). Not reproducible by nature, so it keeps no restart state;
    it must not be used for anything that changes the solution."""

    def __init__(self, interval: float) -> None:
        self.interval = _require_positive_finite("WallTimeInterval interval", interval)
        self.last_wall: float | None = None

    def reset(self) -> None:
        self.last_wall = _time.perf_counter()

    def due(self, sim: "Simulation") -> bool:
        now = _time.perf_counter()
        if self.last_wall is None:
            self.last_wall = now
            return False
        if now - self.last_wall >= self.interval:
            self.last_wall = now
            return True
        return False

    def __repr__(self) -> str:
        return f"WallTimeInterval({self.interval!r})"


class AnyOf:
    """Fires when any of its schedules is due (all of them are asked, so each keeps its
    own clock); trims the time step to the earliest of their actuation times."""

    def __init__(self, *schedules: Schedule) -> None:
        if not schedules:
            raise ValueError("AnyOf needs at least one schedule, got none")
        for schedule in schedules:
            if not hasattr(schedule, "due"):
                raise ValueError(f"AnyOf schedule {schedule!r} has no due(sim) method")
        self.schedules = schedules

    def due(self, sim: "Simulation") -> bool:
        results = [schedule.due(sim) for schedule in self.schedules]
        return any(results)

    def next_time(self, sim: "Simulation") -> float:
        """The earliest next actuation among the schedules the runner lands on."""
        times = [s.next_time(sim) for s in self.schedules
                 if hasattr(s, "next_time") and getattr(s, "land", True)]
        return min(times) if times else math.inf

    def skip_past(self, t: float, tolerance: float) -> None:
        for schedule in self.schedules:
            if hasattr(schedule, "skip_past"):
                schedule.skip_past(t, tolerance)

    def reset(self) -> None:
        for schedule in self.schedules:
            if hasattr(schedule, "reset"):
                schedule.reset()

    def state(self) -> dict[str, Any]:
        return {str(i): s.state() for i, s in enumerate(self.schedules) if hasattr(s, "state")}

    def load_state(self, state: dict[str, Any]) -> None:
        for i, schedule in enumerate(self.schedules):
            if hasattr(schedule, "load_state") and str(i) in state:
                schedule.load_state(state[str(i)])

    def __repr__(self) -> str:
        return "AnyOf(" + ", ".join(repr(s) for s in self.schedules) + ")"
