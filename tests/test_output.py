"""HDF5 snapshots read back exactly, VTU/PVD export read back by meshio, history CSV,
figures."""
from __future__ import annotations

import xml.etree.ElementTree as ElementTree

import meshio
import numpy as np
import pytest

from hybrid.protocol import GridOutput, ParticleOutput
from hybrid.output.hdf5 import read_checkpoint, read_snapshot, write_snapshot
from hybrid.output.history import read_history, write_history
from hybrid.output.plotting import plot_run
from hybrid.output.provenance import package_version
from hybrid.output.vtu import export_vtu
from hybrid.simulation import Simulation, SnapshotWriter, TimeInterval
from hybrid.cases.toy import ToyModel


def sample_outputs(rng: np.random.Generator, count: int = 37):
    x_centres = np.linspace(0.05, 0.95, 10)
    y_centres = np.linspace(0.1, 0.7, 4)
    return {
        "fluid": ParticleOutput(rng.random(count), rng.random(count), {
            "u": rng.normal(size=count), "v": rng.normal(size=count),
            "id": np.arange(count, dtype=np.int64), "nested/p": rng.normal(size=count)}),
        "empty": ParticleOutput(np.zeros(0), np.zeros(0), {"u": np.zeros(0)}),
        "block": GridOutput(x_centres, y_centres, {
            "p": rng.normal(size=(4, 10)), "u": rng.normal(size=(4, 10)),
            "v": rng.normal(size=(4, 10))}),
    }


def test_snapshot_round_trip_is_exact(tmp_path):
    outputs = sample_outputs(np.random.default_rng(1))
    parameters = {"re": 100.0, "nx": 32, "kernel": "wendland_c2", "nested": {"a": [1, 2]},
                  "inf": float("inf")}
    write_snapshot(tmp_path / "s.h5", outputs, time=0.125, step=17, parameters=parameters,
                   metadata={"case": "x"})
    snapshot = read_snapshot(tmp_path / "s.h5")
    assert snapshot.time == 0.125 and snapshot.step == 17
    assert snapshot.parameters == dict(parameters, inf="inf")
    assert snapshot.metadata == {"case": "x"}
    assert snapshot.version == package_version()
    assert snapshot.git_commit
    assert set(snapshot.particles) == {"fluid", "empty"} and set(snapshot.grids) == {"block"}
    for name in ("fluid", "empty"):
        original, back = outputs[name], snapshot.particles[name]
        np.testing.assert_array_equal(back.x, original.x)
        np.testing.assert_array_equal(back.y, original.y)
        assert set(back.fields) == set(original.fields)
        for key, values in original.fields.items():
            assert back.fields[key].dtype == values.dtype
            np.testing.assert_array_equal(back.fields[key], values)
    block = snapshot.grids["block"]
    np.testing.assert_array_equal(block.x_centres, outputs["block"].x_centres)
    for key, values in outputs["block"].fields.items():
        np.testing.assert_array_equal(block.fields[key], values)


def test_snapshot_rejects_mismatched_shapes(tmp_path):
    bad = {"fluid": ParticleOutput(np.zeros(3), np.zeros(3), {"p": np.zeros(4)})}
    with pytest.raises(ValueError, match="particle set 'fluid' field 'p' has shape"):
        write_snapshot(tmp_path / "s.h5", bad, 0.0, 0, {})
    grid = {"g": GridOutput(np.zeros(3), np.zeros(2), {"p": np.zeros((3, 2))})}
    with pytest.raises(ValueError, match=r"expected \(len\(y_centres\), len\(x_centres\)\)"):
        write_snapshot(tmp_path / "s.h5", grid, 0.0, 0, {})
    assert not (tmp_path / "s.h5").exists()


def test_reading_a_snapshot_as_checkpoint_is_refused(tmp_path):
    write_snapshot(tmp_path / "s.h5", {}, 0.0, 0, {})
    with pytest.raises(ValueError, match="is a snapshot file, expected a checkpoint"):
        read_checkpoint(tmp_path / "s.h5")


def test_vtu_export_reads_back_with_meshio(tmp_path):
    rng = np.random.default_rng(2)
    outputs = [sample_outputs(rng, count=n) for n in (37, 41)]
    for index, record in enumerate(outputs):
        write_snapshot(tmp_path / f"snap_{index:05d}.h5", record, 0.5 * index, 10 * index, {})
    pvd_files = export_vtu(tmp_path)
    assert pvd_files[0].name == "series.pvd"
    vtu_dir = tmp_path / "vtu"
    for index, record in enumerate(outputs):
        particles = meshio.read(vtu_dir / f"snap_{index:05d}_fluid.vtu")
        fluid = record["fluid"]
        np.testing.assert_array_equal(particles.points[:, 0], fluid.x)
        np.testing.assert_array_equal(particles.points[:, 1], fluid.y)
        assert particles.cells[0].type == "vertex" and len(particles.cells[0].data) == fluid.x.size
        np.testing.assert_array_equal(particles.point_data["u"], fluid.fields["u"])
        np.testing.assert_array_equal(particles.point_data["nested_p"], fluid.fields["nested/p"])
        np.testing.assert_array_equal(particles.point_data["velocity"][:, 1], fluid.fields["v"])

        grid = meshio.read(vtu_dir / f"snap_{index:05d}_block.vtu")
        block = record["block"]
        assert grid.cells[0].type == "quad" and len(grid.cells[0].data) == 40
        np.testing.assert_array_equal(grid.cell_data["p"][0], block.fields["p"].ravel())
        # Each quad surrounds its cell centre: the mean of its corners is the centre.
        centres = grid.points[grid.cells[0].data].mean(axis=1)
        xx, yy = np.meshgrid(block.x_centres, block.y_centres)
        np.testing.assert_allclose(centres[:, 0], xx.ravel(), atol=1e-14)
        np.testing.assert_allclose(centres[:, 1], yy.ravel(), atol=1e-14)
        assert not (vtu_dir / f"snap_{index:05d}_empty.vtu").exists()

    root = ElementTree.parse(vtu_dir / "series.pvd").getroot()
    datasets = root.find("Collection").findall("DataSet")
    entries = {(float(d.get("timestep")), d.get("file")) for d in datasets}
    assert entries == {(0.5 * i, f"snap_{i:05d}_{name}.vtu") for i in (0, 1)
                       for name in ("fluid", "block")}
    assert len({d.get("part") for d in datasets}) == 2
    for dataset in datasets:
        assert (vtu_dir / dataset.get("file")).is_file()


def test_export_of_a_toy_run_and_figures(tmp_path):
    model = ToyModel(cells=8)
    sim = Simulation(model, stop_time=0.2)
    sim.add_callback(SnapshotWriter(tmp_path), TimeInterval(0.1))
    from hybrid.simulation import HistoryWriter

    sim.add_callback(HistoryWriter(tmp_path / "history.csv"), TimeInterval(0.05))
    sim.run()
    export_vtu(tmp_path)
    last = meshio.read(tmp_path / "vtu" / "snap_00002_grid.vtu")
    np.testing.assert_array_equal(last.cell_data["temperature"][0], model.temperature.ravel())
    figures = plot_run(tmp_path)
    assert [f.name for f in figures] == ["diagnostics.png", "fields.png"]
    for figure in figures:
        assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_history_round_trip_is_exact(tmp_path):
    rng = np.random.default_rng(4)
    rows = [{"time": t, "step": i, "dt": rng.random(), "wall_seconds": rng.random(),
             "energy": rng.normal()} for i, t in enumerate(np.cumsum(rng.random(7)))]
    rows[3]["energy"] = float("nan")
    columns = ["time", "step", "dt", "wall_seconds", "energy", "missing"]
    write_history(tmp_path / "history.csv", rows, columns)
    data = read_history(tmp_path / "history.csv")
    assert list(data) == columns
    assert data["step"].dtype == np.int64
    np.testing.assert_array_equal(data["time"], [r["time"] for r in rows])
    np.testing.assert_array_equal(data["energy"], [r["energy"] for r in rows])
    assert np.isnan(data["missing"]).all()
