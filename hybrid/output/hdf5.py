"""HDF5 snapshots and checkpoints.

Snapshot layout (``snap_XXXXX.h5``)::

    /                      attrs: kind="snapshot", time, step, parameters (JSON),
                                  version, git_commit, metadata (JSON)
    /particles/<set>/x, y  and /particles/<set>/fields/<name>   (1-D, length n)
    /grids/<grid>/x_centres, y_centres and /grids/<grid>/fields/<name>  (ny, nx)

Checkpoint layout (``checkpoint.h5``)::

    /                      attrs: kind="checkpoint", time, step, version, git_commit,
                                  runner_state (JSON), metadata (JSON)
    /models/<i>/state/<array name>   attrs of /models/<i>: time, step_count, parameters (JSON)

Checkpoints are written to ``<name>.tmp`` and moved over the old file with ``os.replace``
only once complete and flushed, so an interrupted write never damages the previous one.
Array names may contain ``/`` (they become nested groups and are read back with the same
name).
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from hybrid.protocol import GridOutput, ParticleOutput
from hybrid.output.provenance import git_commit, package_version, to_json

SNAPSHOT_KIND = "snapshot"
CHECKPOINT_KIND = "checkpoint"


@dataclass
class Snapshot:
    """A snapshot read back: numpy arrays and the metadata stored with them."""

    time: float
    step: int
    parameters: Any
    particles: dict[str, ParticleOutput] = field(default_factory=dict)
    grids: dict[str, GridOutput] = field(default_factory=dict)
    version: str = ""
    git_commit: str = ""
    metadata: dict[str, Any] = field(default_factory=dict)


@dataclass
class Checkpoint:
    """A checkpoint read back: per-model state arrays, times and parameters."""

    time: float
    step: int
    model_states: list[dict[str, np.ndarray]]
    model_times: list[float]
    model_steps: list[int]
    model_parameters: list[Any]
    runner_state: dict[str, Any]
    metadata: dict[str, Any]
    version: str = ""
    git_commit: str = ""


def _h5py():
    import h5py

    return h5py


def _write_arrays(group: Any, arrays: Mapping[str, np.ndarray]) -> None:
    for name, array in arrays.items():
        if not isinstance(name, str) or not name.strip("/"):
            raise ValueError(f"state array name {name!r} must be a non-empty string")
        group.create_dataset(name.strip("/"), data=np.asarray(array))


def _read_arrays(group: Any) -> dict[str, np.ndarray]:
    h5py = _h5py()
    arrays: dict[str, np.ndarray] = {}

    def visit(name: str, item: Any) -> None:
        if isinstance(item, h5py.Dataset):
            arrays[name] = item[()] if item.shape == () else item[...]

    group.visititems(visit)
    # h5py returns 0-d datasets as numpy scalars; give arrays back as arrays.
    return {name: np.asarray(value) for name, value in arrays.items()}


def _json_attr(attrs: Any, key: str, default: Any = None) -> Any:
    if key not in attrs:
        return default
    value = attrs[key]
    if isinstance(value, bytes):
        value = value.decode()
    return json.loads(value)


def _str_attr(attrs: Any, key: str) -> str:
    value = attrs.get(key, "")
    return value.decode() if isinstance(value, bytes) else str(value)


def write_snapshot(path: str | os.PathLike, outputs: Mapping[str, ParticleOutput | GridOutput],
                   time: float, step: int, parameters: Any,
                   metadata: Mapping[str, Any] | None = None) -> Path:
    """Write the named particle sets and grids of one output time to ``path``."""
    h5py = _h5py()
    path = Path(path)
    for name, record in outputs.items():
        _check_output_record(name, record)
    temporary = path.with_name(path.name + ".tmp")
    with h5py.File(temporary, "w") as handle:
        _write_header(handle, SNAPSHOT_KIND, time, step, metadata)
        handle.attrs["parameters"] = to_json(parameters)
        particles = handle.create_group("particles")
        grids = handle.create_group("grids")
        for name, record in outputs.items():
            if isinstance(record, ParticleOutput):
                group = particles.create_group(name)
                group.create_dataset("x", data=np.asarray(record.x))
                group.create_dataset("y", data=np.asarray(record.y))
                _write_arrays(group.create_group("fields"), record.fields)
            else:
                group = grids.create_group(name)
                group.create_dataset("x_centres", data=np.asarray(record.x_centres))
                group.create_dataset("y_centres", data=np.asarray(record.y_centres))
                _write_arrays(group.create_group("fields"), record.fields)
    os.replace(temporary, path)
    return path


def _check_output_record(name: str, record: Any) -> None:
    if isinstance(record, ParticleOutput):
        n = np.shape(record.x)
        if np.ndim(record.x) != 1 or np.shape(record.y) != n:
            raise ValueError(f"particle set {name!r}: x and y must be 1-D of equal length, "
                             f"got shapes {np.shape(record.x)} and {np.shape(record.y)}")
        for key, values in record.fields.items():
            if np.shape(values)[:1] != n:
                raise ValueError(f"particle set {name!r} field {key!r} has shape "
                                 f"{np.shape(values)}, expected first dimension {n[0]}")
    elif isinstance(record, GridOutput):
        shape = (np.size(record.y_centres), np.size(record.x_centres))
        for key, values in record.fields.items():
            if np.shape(values) != shape:
                raise ValueError(f"grid {name!r} field {key!r} has shape {np.shape(values)}, "
                                 f"expected (len(y_centres), len(x_centres)) = {shape}")
    else:
        raise ValueError(f"output {name!r} is a {type(record).__name__}, expected "
                         "ParticleOutput or GridOutput")


def _write_header(handle: Any, kind: str, time: float, step: int,
                  metadata: Mapping[str, Any] | None) -> None:
    handle.attrs["kind"] = kind
    handle.attrs["time"] = float(time)
    handle.attrs["step"] = int(step)
    handle.attrs["version"] = package_version()
    handle.attrs["git_commit"] = git_commit()
    handle.attrs["metadata"] = to_json(dict(metadata or {}))


def _open_kind(path: str | os.PathLike, kind: str) -> Any:
    h5py = _h5py()
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{kind} file {str(path)!r} does not exist")
    try:
        handle = h5py.File(path, "r")
    except OSError as error:
        raise ValueError(f"{kind} file {str(path)!r} is not a readable HDF5 file ({error})") \
            from None
    found = _str_attr(handle.attrs, "kind")
    if found != kind:
        handle.close()
        raise ValueError(f"file {str(path)!r} is a {found or 'foreign HDF5'} file, "
                         f"expected a {kind}")
    return handle


def read_snapshot(path: str | os.PathLike) -> Snapshot:
    """Read a snapshot written by :func:`write_snapshot` into numpy arrays."""
    with _open_kind(path, SNAPSHOT_KIND) as handle:
        snapshot = Snapshot(
            time=float(handle.attrs["time"]), step=int(handle.attrs["step"]),
            parameters=_json_attr(handle.attrs, "parameters"),
            version=_str_attr(handle.attrs, "version"),
            git_commit=_str_attr(handle.attrs, "git_commit"),
            metadata=_json_attr(handle.attrs, "metadata", {}))
        for name, group in handle["particles"].items():
            snapshot.particles[name] = ParticleOutput(
                x=group["x"][...], y=group["y"][...], fields=_read_arrays(group["fields"]))
        for name, group in handle["grids"].items():
            snapshot.grids[name] = GridOutput(
                x_centres=group["x_centres"][...], y_centres=group["y_centres"][...],
                fields=_read_arrays(group["fields"]))
    return snapshot


def write_checkpoint(path: str | os.PathLike, model_states: list[Mapping[str, np.ndarray]],
                     model_times: list[float], model_steps: list[int],
                     model_parameters: list[Any], runner_state: Mapping[str, Any],
                     metadata: Mapping[str, Any] | None = None) -> Path:
    """Write a restartable checkpoint atomically (``path.tmp`` then ``os.replace``)."""
    h5py = _h5py()
    path = Path(path)
    if not (len(model_states) == len(model_times) == len(model_steps) == len(model_parameters)):
        raise ValueError("model_states, model_times, model_steps and model_parameters must "
                         "have one entry per model")
    temporary = path.with_name(path.name + ".tmp")
    try:
        with h5py.File(temporary, "w") as handle:
            _write_header(handle, CHECKPOINT_KIND, model_times[0], model_steps[0], metadata)
            handle.attrs["runner_state"] = to_json(dict(runner_state))
            models = handle.create_group("models")
            for index, arrays in enumerate(model_states):
                group = models.create_group(str(index))
                group.attrs["time"] = float(model_times[index])
                group.attrs["step_count"] = int(model_steps[index])
                group.attrs["parameters"] = to_json(model_parameters[index])
                _write_arrays(group.create_group("state"), arrays)
            handle.flush()
        _fsync(temporary)
        os.replace(temporary, path)
        _fsync_directory(path.parent)
    except BaseException:
        # Leave the previous checkpoint alone; remove the half-written one if we can.
        try:
            temporary.unlink()
        except OSError:
            pass
        raise
    return path


def _fsync(path: Path) -> None:
    with open(path, "rb") as handle:
        os.fsync(handle.fileno())


def _fsync_directory(directory: Path) -> None:
    try:
        descriptor = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(descriptor)
    except OSError:
        pass
    finally:
        os.close(descriptor)


def read_checkpoint(path: str | os.PathLike) -> Checkpoint:
    """Read a checkpoint written by :func:`write_checkpoint`."""
    with _open_kind(path, CHECKPOINT_KIND) as handle:
        models = handle["models"]
        indices = sorted(models.keys(), key=int)
        return Checkpoint(
            time=float(handle.attrs["time"]), step=int(handle.attrs["step"]),
            model_states=[_read_arrays(models[i]["state"]) for i in indices],
            model_times=[float(models[i].attrs["time"]) for i in indices],
            model_steps=[int(models[i].attrs["step_count"]) for i in indices],
            model_parameters=[_json_attr(models[i].attrs, "parameters") for i in indices],
            runner_state=_json_attr(handle.attrs, "runner_state", {}),
            metadata=_json_attr(handle.attrs, "metadata", {}),
            version=_str_attr(handle.attrs, "version"),
            git_commit=_str_attr(handle.attrs, "git_commit"))
