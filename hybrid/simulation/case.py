"""The one type every case builder returns: the model to run and what belongs with it."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

Report = Callable[[Path, Mapping[str, np.ndarray], Any], dict]


@dataclass
class Case:
    """A runnable case: ``model`` (the ``Model`` protocol), the ``parameters`` it was built
    with, the declared ``scene`` if it came from one, an optional ``report(run_dir, history,
    model) -> dict`` written after a run, and the default ``stop_time``."""

    name: str
    model: Any
    parameters: dict = field(default_factory=dict)
    scene: Any = None
    report: Report | None = None
    stop_time: float | None = None
