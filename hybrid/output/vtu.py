"""Export of HDF5 snapshots to VTU files and a ParaView time series.

``export_vtu(run_dir)`` writes, under ``run_dir/vtu``, one ``.vtu`` per particle set and per
grid per snapshot (through meshio: particles as ``vertex`` cells with point data, grids as
``quad`` cells with cell data), and ``.pvd`` collections: ``series.pvd`` holds every set as
a ``part`` of each time step, so ParaView opens particles and FV blocks together as one
multiblock time series; ``<set>.pvd`` holds one set alone.

PVD (a small XML file naming the VTU files and their times) is used rather than XDMF
because ParaView reads a VTU series through it natively and the format needs no HDF5
reader; the HDF5 snapshots stay the primary, numpy-readable output.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Iterable
from xml.sax.saxutils import quoteattr

import numpy as np

from hybrid.protocol import GridOutput, ParticleOutput

SNAPSHOT_GLOB = "snap_[0-9][0-9][0-9][0-9][0-9].h5"


def _vtk_name(name: str) -> str:
    return name.replace("/", "_")


def _with_velocity(fields: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Fields plus a 3-component ``velocity`` vector when ``u`` and ``v`` are present,
    so ParaView can draw glyphs and streamlines directly."""
    data = {_vtk_name(k): np.asarray(v) for k, v in fields.items()}
    if "u" in data and "v" in data and data["u"].shape == data["v"].shape \
            and data["u"].ndim == 1 and "velocity" not in data:
        data["velocity"] = np.column_stack([data["u"], data["v"], np.zeros_like(data["u"])])
    return data


def particles_to_mesh(record: ParticleOutput):
    """A meshio mesh with one vertex cell per particle and the fields as point data."""
    import meshio

    x = np.asarray(record.x, dtype=np.float64)
    points = np.column_stack([x, np.asarray(record.y, dtype=np.float64), np.zeros_like(x)])
    cells = [("vertex", np.arange(x.size, dtype=np.int64).reshape(-1, 1))]
    return meshio.Mesh(points, cells, point_data=_with_velocity(record.fields))


def _nodes_from_centres(centres: np.ndarray) -> np.ndarray:
    centres = np.asarray(centres, dtype=np.float64)
    if centres.size == 1:
        return np.array([centres[0] - 0.5, centres[0] + 0.5])
    middle = 0.5 * (centres[1:] + centres[:-1])
    return np.concatenate([[2 * centres[0] - middle[0]], middle, [2 * centres[-1] - middle[-1]]])


def grid_to_mesh(record: GridOutput):
    """A meshio mesh of quad cells around the cell centres, the fields as cell data (nodes
    half-way between centres, the outer ones mirrored)."""
    import meshio

    x_nodes = _nodes_from_centres(record.x_centres)
    y_nodes = _nodes_from_centres(record.y_centres)
    nx, ny = x_nodes.size - 1, y_nodes.size - 1
    xx, yy = np.meshgrid(x_nodes, y_nodes)
    points = np.column_stack([xx.ravel(), yy.ravel(), np.zeros(xx.size)])
    j, i = np.meshgrid(np.arange(ny), np.arange(nx), indexing="ij")
    corner = (j * (nx + 1) + i).ravel()
    quads = np.column_stack([corner, corner + 1, corner + nx + 2, corner + nx + 1])
    cell_data = {name: [np.asarray(values).reshape(ny * nx, *np.shape(values)[2:])]
                 for name, values in _with_grid_velocity(record.fields, ny, nx).items()}
    return meshio.Mesh(points, [("quad", quads.astype(np.int64))], cell_data=cell_data)


def _with_grid_velocity(fields: dict[str, np.ndarray], ny: int, nx: int) -> dict[str, np.ndarray]:
    data = {_vtk_name(k): np.asarray(v) for k, v in fields.items()}
    if "u" in data and "v" in data and "velocity" not in data:
        data["velocity"] = np.stack([data["u"], data["v"], np.zeros_like(data["u"])], axis=-1)
    return data


def write_pvd(path: str | os.PathLike, entries: Iterable[tuple[float, int, str]]) -> Path:
    """A ParaView collection: ``entries`` are (time, part, file relative to the .pvd)."""
    path = Path(path)
    lines = ['<?xml version="1.0"?>',
             '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
             "  <Collection>"]
    for time, part, file_name in entries:
        lines.append(f'    <DataSet timestep="{time!r}" group="" part="{part}" '
                     f"file={quoteattr(file_name)}/>")
    lines += ["  </Collection>", "</VTKFile>", ""]
    path.write_text("\n".join(lines))
    return path


def snapshot_paths(run_dir: str | os.PathLike) -> list[Path]:
    return sorted(Path(run_dir).glob(SNAPSHOT_GLOB))


def export_vtu(run_dir: str | os.PathLike, out_dir: str | os.PathLike | None = None) -> list[Path]:
    """Convert every ``snap_XXXXX.h5`` of ``run_dir``; returns the ``.pvd`` files written
    (``series.pvd`` first)."""
    import meshio

    from hybrid.output.hdf5 import read_snapshot

    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ValueError(f"run directory {str(run_dir)!r} does not exist")
    snapshots = snapshot_paths(run_dir)
    if not snapshots:
        raise ValueError(f"run directory {str(run_dir)!r} holds no snapshots "
                         f"({SNAPSHOT_GLOB}); run a case with --out {run_dir} first")
    out_dir = run_dir / "vtu" if out_dir is None else Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    for stale in list(out_dir.glob("*.vtu")) + list(out_dir.glob("*.pvd")):
        stale.unlink()
    parts: dict[str, int] = {}
    series: list[tuple[float, int, str]] = []
    per_set: dict[str, list[tuple[float, int, str]]] = {}
    for path in snapshots:
        snapshot = read_snapshot(path)
        # An empty particle set is left out of that time step (VTU readers, meshio's
        # among them, reject zero-point files); the part is simply absent then.
        meshes = [(name, particles_to_mesh(record)) for name, record in
                  snapshot.particles.items() if np.size(record.x) > 0]
        meshes += [(name, grid_to_mesh(record)) for name, record in snapshot.grids.items()]
        for name, mesh in meshes:
            part = parts.setdefault(name, len(parts))
            file_name = f"{path.stem}_{_vtk_name(name)}.vtu"
            meshio.write(out_dir / file_name, mesh, file_format="vtu")
            series.append((snapshot.time, part, file_name))
            per_set.setdefault(name, []).append((snapshot.time, 0, file_name))
    written = [write_pvd(out_dir / "series.pvd", series)]
    for name, entries in per_set.items():
        written.append(write_pvd(out_dir / f"{_vtk_name(name)}.pvd", entries))
    return written
