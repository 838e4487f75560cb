"""Figures of a run directory (matplotlib, Agg backend): diagnostics against time from
``history.csv`` and the fields of the last snapshot."""
from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

_SKIP_COLUMNS = {"time", "step", "wall_seconds"}


def pyplot():
    """matplotlib's pyplot on the file-only backend (run figures never open a window)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(figure, path: str | os.PathLike, dpi: int = 110) -> Path:
    """Lay out, write (creating the folder) and close a figure: every figure of the package
    ends this way, and a closed figure frees its memory in long scripts."""
    import matplotlib.pyplot as plt

    path = Path(path)
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=dpi)
    plt.close(figure)
    return path


def plot_history(run_dir: str | os.PathLike, out_path: str | os.PathLike | None = None) -> Path:
    """One panel per diagnostic of ``run_dir/history.csv`` against time."""
    from hybrid.output.history import read_history

    run_dir = Path(run_dir)
    history = read_history(run_dir / "history.csv")
    columns = [c for c in history if c not in _SKIP_COLUMNS]
    if not columns or history["time"].size == 0:
        raise ValueError(f"history file {str(run_dir / 'history.csv')!r} has no diagnostic rows")
    plt = pyplot()
    count = len(columns)
    cols = min(3, count)
    rows = math.ceil(count / cols)
    figure, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 2.8 * rows), squeeze=False)
    for axis, column in zip(axes.ravel(), columns):
        values = history[column]
        axis.plot(history["time"], values, marker=".", linewidth=1.0)
        finite = values[np.isfinite(values)]
        if finite.size and np.ptp(finite) <= 1e-9 * max(np.max(np.abs(finite)), 1e-300):
            # A constant (conserved) quantity: show its value, not round-off wiggles.
            centre = float(finite[0])
            half = 0.05 * abs(centre) if centre else 1.0
            axis.set_ylim(centre - half, centre + half)
        axis.ticklabel_format(axis="y", useOffset=False)
        axis.set_title(column, fontsize=10)
        axis.set_xlabel("time")
        axis.grid(True, alpha=0.3)
    for axis in axes.ravel()[count:]:
        axis.set_visible(False)
    return save_figure(figure, run_dir / "diagnostics.png" if out_path is None else out_path)


def _colour_field(fields: dict[str, np.ndarray]) -> tuple[str, np.ndarray] | None:
    if "u" in fields and "v" in fields:
        return "speed", np.hypot(fields["u"], fields["v"])
    for name, values in fields.items():
        values = np.asarray(values)
        if np.issubdtype(values.dtype, np.floating):
            return name, values
    return None


def plot_snapshot(snapshot_path: str | os.PathLike, out_path: str | os.PathLike) -> Path:
    """Particle sets (scatter) and grids (image) of one snapshot, coloured by speed or by
    their first float field."""
    from hybrid.output.hdf5 import read_snapshot

    snapshot = read_snapshot(snapshot_path)
    plt = pyplot()
    items = list(snapshot.grids.items()) + list(snapshot.particles.items())
    if not items:
        raise ValueError(f"snapshot {str(snapshot_path)!r} holds no particle sets or grids")
    figure, axes = plt.subplots(1, len(items), figsize=(4.6 * len(items), 4.0), squeeze=False)
    for axis, (name, record) in zip(axes.ravel(), items):
        chosen = _colour_field(record.fields)
        label = chosen[0] if chosen else ""
        if hasattr(record, "x_centres"):
            if chosen is not None:
                extent = _extent(record.x_centres, record.y_centres)
                image = axis.imshow(chosen[1], origin="lower", extent=extent, aspect="equal")
                figure.colorbar(image, ax=axis, shrink=0.8)
        else:
            colours = chosen[1] if chosen is not None else None
            scatter = axis.scatter(record.x, record.y, c=colours, s=6, linewidths=0)
            if chosen is not None:
                figure.colorbar(scatter, ax=axis, shrink=0.8)
            axis.set_aspect("equal")
        axis.set_title(f"{name}: {label} at t = {snapshot.time:.4g}", fontsize=10)
        axis.set_xlabel("x")
        axis.set_ylabel("y")
    return save_figure(figure, out_path)


def _extent(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float, float]:
    dx = float(x[1] - x[0]) if np.size(x) > 1 else 1.0
    dy = float(y[1] - y[0]) if np.size(y) > 1 else 1.0
    return (float(x[0]) - dx / 2, float(x[-1]) + dx / 2, float(y[0]) - dy / 2,
            float(y[-1]) + dy / 2)


def plot_run(run_dir: str | os.PathLike) -> list[Path]:
    """``diagnostics.png`` from the history and ``fields.png`` from the last snapshot."""
    from hybrid.output.vtu import snapshot_paths

    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ValueError(f"run directory {str(run_dir)!r} does not exist")
    written = [plot_history(run_dir)]
    snapshots = snapshot_paths(run_dir)
    if snapshots:
        written.append(plot_snapshot(snapshots[-1], run_dir / "fields.png"))
    return written
