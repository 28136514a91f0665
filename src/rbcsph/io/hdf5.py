"""HDF5 snapshots and restart files (h5py).

Layout of a snapshot file::

    /                       attribute "metadata": JSON text (run configuration etc., see write_metadata)
    /snapshots/000000       one group per snapshot, named by the step number zero-padded to 6 digits
                            (more digits past step 999999); attributes "step" (int64), "time" (float64, s)
                            and any extra attributes the caller gave
    /snapshots/000000/pos   one dataset per array, as given (e.g. pos (N, 3), vel (N, 3), rho (N,))

Values are stored as given, in the caller's SI units. A snapshot is first written as the group ``/incomplete``
and renamed into ``/snapshots`` once all its datasets are written, then the file is flushed: a run killed
between snapshots (or while writing one) leaves a readable file whose ``/snapshots`` holds only complete ones.
The file uses the default (oldest) HDF5 format on purpose: newer formats mark a file open for writing and a
killed run would leave a file HDF5 refuses to open until ``h5clear -s`` is run on it.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import h5py
import numpy as np

from rbcsph.errors import InputError

_SNAPSHOTS = "snapshots"
_STAGING = "incomplete"
_COMPRESS_BYTES = 1 << 16  # arrays at least this large are compressed when compression is on
_MODES = ("r", "r+", "a", "w", "x")


class SnapshotFile:
    """An HDF5 file of snapshots ``(step, time, arrays)`` and run metadata; usable as a context manager.

    ``mode`` is h5py's: ``"r"`` read, ``"r+"`` read/write an existing file, ``"a"`` read/write (create if
    missing), ``"w"`` create (replacing), ``"x"`` create (fail if it exists). ``compression=True`` stores arrays
    of 64 KiB or more with gzip level 1 and byte shuffling (smaller files, about 10 times slower to write).
    """

    def __init__(self, path: str | os.PathLike, mode: str = "a", compression: bool = False) -> None:
        if mode not in _MODES:
            raise InputError(f"snapshot file mode {mode!r}: use one of {', '.join(_MODES)}")
        self.path = Path(path)
        self.compression = compression
        try:
            self._file = h5py.File(self.path, mode)
        except OSError as error:
            raise InputError(f"cannot open snapshot file {self.path} (mode {mode!r}): {error}") from None
        if mode != "r" and _STAGING in self._file:
            del self._file[_STAGING]  # left by a run killed while writing a snapshot

    def write_snapshot(
        self, step: int, time: float, arrays: dict[str, np.ndarray], attrs: dict | None = None
    ) -> None:
        """Append snapshot ``step`` at ``time`` with one dataset per array; flush the file.

        ``step`` must be larger than every step already stored (use :meth:`truncate_after` on resume).
        ``attrs`` are extra scalar/string/small-array attributes of the snapshot group.
        """
        step, time = int(step), float(time)
        if step < 0:
            raise InputError(f"snapshot step {step} is negative")
        existing = self.steps()
        if existing and step <= existing[-1]:
            raise InputError(f"snapshot step {step} is not after the last stored step {existing[-1]}")
        if _STAGING in self._file:
            del self._file[_STAGING]
        group = self._file.create_group(_STAGING)
        for name, value in arrays.items():
            self._write_array(group, name, np.asarray(value))
        group.attrs.update(attrs or {})
        group.attrs["step"] = np.int64(step)
        group.attrs["time"] = np.float64(time)
        self._file.require_group(_SNAPSHOTS)
        self._file.move(_STAGING, f"{_SNAPSHOTS}/{_group_name(step)}")
        self._file.flush()

    def write_metadata(self, metadata: dict) -> None:
        """Store ``metadata`` (JSON-serialisable; NumPy values and paths are converted) as the root attribute."""
        try:
            text = json.dumps(metadata, default=_json_default, sort_keys=True)
        except TypeError as error:
            raise InputError(f"run metadata: {error}") from None
        self._file.attrs["metadata"] = text
        self._file.flush()

    def read_metadata(self) -> dict:
        """The metadata dictionary written by :meth:`write_metadata` (empty if none)."""
        text = self._file.attrs.get("metadata")
        return {} if text is None else json.loads(text)

    def steps(self) -> list[int]:
        """The stored snapshot steps, increasing."""
        group = self._file.get(_SNAPSHOTS)
        return [] if group is None else sorted(int(name) for name in group if name.isdigit())

    def times(self) -> list[float]:
        """The stored snapshot times (s), in step order."""
        return [float(self._group(step).attrs["time"]) for step in self.steps()]

    def read_snapshot(self, step: int | None = None) -> tuple[int, float, dict[str, np.ndarray]]:
        """``(step, time, arrays)`` of snapshot ``step`` (the last one when None)."""
        group = self._group(self._resolve(step))
        arrays = {name: dataset[()] for name, dataset in group.items()}
        return int(group.attrs["step"]), float(group.attrs["time"]), arrays

    def snapshot_attrs(self, step: int | None = None) -> dict:
        """All attributes of snapshot ``step`` (the last one when None), including ``step`` and ``time``."""
        return {key: _plain(value) for key, value in self._group(self._resolve(step)).attrs.items()}

    def truncate_after(self, step: int) -> list[int]:
        """Delete the snapshots with a step larger than ``step``; return the deleted steps.

        HDF5 reuses the freed space for snapshots written before the file is closed (the resume case); it
        does not shrink the file (``h5repack`` does).
        """
        removed = [s for s in self.steps() if s > step]
        for s in removed:
            del self._file[f"{_SNAPSHOTS}/{_group_name(s)}"]
        self._file.flush()
        return removed

    def flush(self) -> None:
        """Write everything buffered to disk."""
        self._file.flush()

    def close(self) -> None:
        """Close the file (safe to call twice)."""
        if self._file.id.valid:
            self._file.close()

    def __enter__(self) -> SnapshotFile:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def _write_array(self, group: h5py.Group, name: str, value: np.ndarray) -> None:
        if not isinstance(name, str) or not name or "/" in name or name == ".":
            raise InputError(f"snapshot array name {name!r}: a non-empty string without '/' is needed")
        options = {}
        if self.compression and value.nbytes >= _COMPRESS_BYTES:
            options = {"compression": "gzip", "compression_opts": 1, "shuffle": True}
        group.create_dataset(name, data=value, **options)

    def _resolve(self, step: int | None) -> int:
        steps = self.steps()
        if not steps:
            raise InputError(f"snapshot file {self.path} holds no snapshots")
        if step is None:
            return steps[-1]
        if int(step) not in steps:
            raise InputError(f"snapshot file {self.path} has no step {step} (it has steps {steps[0]}..{steps[-1]})")
        return int(step)

    def _group(self, step: int) -> h5py.Group:
        return self._file[f"{_SNAPSHOTS}/{_group_name(step)}"]


def read_series(path: str | os.PathLike, field: str) -> tuple[np.ndarray, list[np.ndarray]]:
    """``(times, arrays)`` of one field over all snapshots of the file at ``path``, in step order."""
    with SnapshotFile(path, "r") as snapshots:
        times, arrays = [], []
        for step in snapshots.steps():
            group = snapshots._group(step)
            if field not in group:
                raise InputError(f"snapshot {step} of {path} has no field {field!r} (it has {sorted(group)})")
            times.append(float(group.attrs["time"]))
            arrays.append(group[field][()])
    return np.array(times, dtype=np.float64), arrays


def _group_name(step: int) -> str:
    return f"{step:06d}"


def _json_default(value):
    """Turn NumPy scalars and arrays and paths into JSON values."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    raise TypeError(f"metadata value {value!r} of type {type(value).__name__} is not JSON-serialisable")


def _plain(value):
    """HDF5 attribute values as Python values: NumPy scalars to numbers, bytes to text."""
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.generic):
        return value.item()
    return value
