"""ParaView output: one VTK XML unstructured-grid file (``.vtu``) per snapshot plus a ``.pvd`` collection.

Files written in ``directory`` by :class:`ParaViewSeries` (``name="particles"``):

- ``particles_000000.vtu``, ``particles_000001.vtu``, ...: the particles of one snapshot as points, each point
  also a ``VTK_VERTEX`` cell so ParaView shows them without a glyph filter. Point data: one array per field,
  ``(N,)`` scalars or ``(N, 3)`` vectors (3 components), in the order given. The time is in the ``.pvd``.
  Binary, raw appended data, UInt64 block headers (no size limit), native byte order.
- ``particles.pvd``: the collection, one ``<DataSet timestep="t" file="particles_000000.vtu"/>`` per snapshot,
  rewritten (to a temporary file, then renamed) after every snapshot, so an interrupted run leaves a valid
  collection that lists every complete ``.vtu``.

:func:`write_walls_vtk` writes the tank (its 12 edges as lines), the box obstacles (hexahedra) and the extra
planes (squares) in one ``.vtu``, for display with the particles; with moving walls
:meth:`ParaViewSeries.write_walls` writes them at every snapshot as a series of their own (``walls.pvd``). Values are written as given: the caller's SI units (m, m/s, kg/m^3,
Pa, s).

All files are written by pyevtk: the high-level writer for the walls, and pyevtk's ``VtkFile`` for the
particles, with the binary blocks written after pyevtk's ``appendHeader`` as whole arrays (pyevtk's own
``appendData`` packs vectors one value at a time, about 1 s per million particles and vector).
"""

from __future__ import annotations

import os
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from pyevtk.hl import unstructuredGridToVTK
from pyevtk.vtk import (
    VtkFile,
    VtkGroup,
    VtkHexahedron,
    VtkLine,
    VtkQuad,
    VtkUnstructuredGrid,
    VtkVertex,
    np_to_vtk,
)

from rbcsph.errors import InputError

_NAME = re.compile(r"^[A-Za-z0-9_.-]+$")
_FIELD_NAME = re.compile(r"^[^<>&\"']+$")


class ParaViewSeries:
    """A time series of particle snapshots for ParaView: ``{name}_{index:06d}.vtu`` files and ``{name}.pvd``.

    ``append=False`` starts a new collection (an existing ``{name}.pvd`` is replaced at once by an empty one;
    old ``.vtu`` files are overwritten as the new run reaches their numbers). ``append=True`` continues an
    existing collection (for a restart): it keeps the entries with ``time < restart_time`` (all entries when
    ``restart_time`` is None), deletes the ``.vtu`` files of the entries it drops, and numbers new files after
    the last kept one. Snapshot times must increase strictly.
    """

    def __init__(
        self,
        directory: str | os.PathLike,
        name: str = "particles",
        append: bool = False,
        restart_time: float | None = None,
    ) -> None:
        if not _NAME.match(name):
            raise InputError(f"ParaView series name {name!r}: use letters, digits, '_', '-' or '.' only")
        self.directory = Path(directory)
        self.name = name
        self.directory.mkdir(parents=True, exist_ok=True)
        self._entries: list[tuple[float, str]] = []
        self._next_index = 0
        if append and self.pvd_path.exists():
            self._resume(restart_time)
        self._write_pvd()

    @property
    def pvd_path(self) -> Path:
        """Path of the ``.pvd`` collection file."""
        return self.directory / f"{self.name}.pvd"

    @property
    def entries(self) -> list[tuple[float, str]]:
        """The collection so far: ``(time, file name relative to the directory)`` in time order."""
        return list(self._entries)

    def write(self, time: float, positions: np.ndarray, fields: dict[str, np.ndarray] | None = None) -> Path:
        """Write one snapshot (``.vtu``) at ``time`` and update the ``.pvd``; return the ``.vtu`` path.

        ``positions`` is ``(N, 3)``; each field is ``(N,)`` or ``(N, 3)`` (bool is stored as UInt8).
        """
        time = self._next_time(time)
        pos = _as_points(positions)
        point_data = {key: _as_field(key, value, len(pos)) for key, value in (fields or {}).items()}
        return self._add(time, lambda base: _write_points_vtu(base, pos, point_data))

    def write_walls(self, time: float, tank_corners, boxes: np.ndarray | None = None,
                    planes: np.ndarray | None = None, plane_size: float = 1.0, box_corners=None) -> Path:
        """Write the walls at ``time`` as one ``.vtu`` of the series (:func:`write_walls_vtk`: the tank's 12
        edges from its 8 corners ``(8, 3)`` in VTK hexahedron order, so a turned tank is drawn turned, the
        boxes as hexahedra (from ``box_corners`` ``(B, 8, 3)`` if given: turned boxes), each plane of
        ``planes`` as a square of side ``plane_size`` centred on its point) and update the ``.pvd``."""
        time = self._next_time(time)
        return self._add(time, lambda base: write_walls_vtk(base, None, None, boxes, corners=tank_corners,
                                                            planes=planes, plane_size=plane_size,
                                                            box_corners=box_corners))

    def _next_time(self, time: float) -> float:
        """``time`` as a float, refused unless finite and after the last snapshot's."""
        time = float(time)
        if not np.isfinite(time):
            raise InputError(f"snapshot time {time} is not finite")
        if self._entries and time <= self._entries[-1][0]:
            raise InputError(f"snapshot time {time!r} is not after the last one, {self._entries[-1][0]!r}")
        return time

    def _add(self, time: float, write) -> Path:
        """Write one file with ``write(base)`` (which writes ``base + '.vtu'``) and enter it at ``time``."""
        file_name = f"{self.name}_{self._next_index:06d}.vtu"
        final = self.directory / file_name
        temporary = self.directory / f".{file_name}.tmp"
        try:
            write(str(temporary))
            os.replace(f"{temporary}.vtu", final)
        finally:
            Path(f"{temporary}.vtu").unlink(missing_ok=True)
        self._entries.append((time, file_name))
        self._next_index += 1
        self._write_pvd()
        return final

    def close(self) -> None:
        """Write the ``.pvd`` a last time (it is already up to date after each snapshot)."""
        self._write_pvd()

    def __enter__(self) -> ParaViewSeries:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def _resume(self, restart_time: float | None) -> None:
        """Load the existing collection, drop entries at or after ``restart_time`` and their files."""
        entries = read_pvd(self.pvd_path)
        keep = [(t, f) for t, f in entries if restart_time is None or t < restart_time]
        kept_files = {f for _, f in keep}
        for _, file_name in entries:
            if file_name not in kept_files and _file_number(file_name, self.name) is not None:
                (self.directory / file_name).unlink(missing_ok=True)
        self._entries = keep
        numbers = [n for n in (_file_number(f, self.name) for _, f in keep) if n is not None]
        self._next_index = max(numbers, default=-1) + 1

    def _write_pvd(self) -> None:
        """Rewrite the whole ``.pvd`` with pyevtk's VtkGroup into a temporary file and rename it."""
        temporary = self.directory / f".{self.name}.pvd.tmp"
        group = VtkGroup(str(temporary))
        for time, file_name in self._entries:
            group.addFile(str(self.directory / file_name), sim_time=repr(time))
        group.save()
        os.replace(f"{temporary}.pvd", self.pvd_path)


def read_pvd(path: str | os.PathLike) -> list[tuple[float, str]]:
    """The ``(time, file)`` entries of a ``.pvd`` collection, in file order (files relative to the ``.pvd``)."""
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as error:
        raise InputError(f"cannot read ParaView collection {path}: {error}") from None
    return [(float(d.get("timestep")), d.get("file")) for d in root.iter("DataSet")]


def write_walls_vtk(
    path: str | os.PathLike, lo, hi, boxes: np.ndarray | None = None, *, corners=None,
    planes: np.ndarray | None = None, plane_size: float = 1.0, box_corners=None
) -> Path:
    """Write the tank ``[lo, hi]`` as its 12 edges (lines) and each obstacle box as a hexahedron to ``path``.

    ``boxes`` is ``(B, 6)``, rows ``[xmin, ymin, zmin, xmax, ymax, zmax]``. ``corners`` (``(8, 3)``, VTK
    hexahedron order) gives the tank's corners instead of ``lo``, ``hi`` (a moved or turned tank). Each row
    ``[px, py, pz, nx, ny, nz]`` of ``planes`` is drawn as a square (a quad) of side ``plane_size`` centred on
    its point. ``box_corners`` (``(B, 8, 3)``, the same order) gives the boxes' corners instead of their rows
    (turned boxes: :meth:`rbcsph.walls.motion.WallMotion.box_corners`). Cell data ``part``: 0 for the tank edges, ``k`` (1-based) for the k-th box, then the planes
    (numbered on after the boxes). Returns the ``.vtu`` path (``.vtu`` is added if missing).
    """
    if corners is None:
        lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
        if lo.shape != (3,) or hi.shape != (3,) or not np.all(lo < hi):
            raise InputError(f"tank corners lo={lo.tolist()}, hi={hi.tolist()}: need 3 values each with lo < hi")
        tank = _box_corners(lo, hi)
    else:
        tank = np.asarray(corners, dtype=np.float64)
        if tank.shape != (8, 3) or not np.all(np.isfinite(tank)):
            raise InputError(f"tank corners: need 8 finite points (8, 3), got shape {tank.shape}")
    boxes = np.zeros((0, 6)) if boxes is None else np.asarray(boxes, dtype=np.float64).reshape(-1, 6)
    for k, box in enumerate(boxes):
        if not np.all(box[:3] < box[3:]):
            raise InputError(f"obstacle box {k}: {box.tolist()} needs min < max on every axis")
    planes = np.zeros((0, 6)) if planes is None else np.asarray(planes, dtype=np.float64).reshape(-1, 6)
    if box_corners is None:
        hexes = [_box_corners(b[:3], b[3:]) for b in boxes]
    else:
        hexes = list(np.asarray(box_corners, dtype=np.float64).reshape(-1, 8, 3))
        if len(hexes) != len(boxes):
            raise InputError(f"box corners: {len(hexes)} boxes' corners for {len(boxes)} boxes")
    corners = [tank] + hexes + [_plane_square(p, plane_size) for p in planes]
    points = np.vstack(corners)
    edges = np.array([[0, 1], [1, 2], [2, 3], [3, 0], [4, 5], [5, 6], [6, 7], [7, 4],
                      [0, 4], [1, 5], [2, 6], [3, 7]])
    first_plane = 8 * (len(boxes) + 1)
    connectivity = np.concatenate([edges.ravel()] + [8 * (k + 1) + np.arange(8) for k in range(len(boxes))]
                                  + [first_plane + 4 * k + np.arange(4) for k in range(len(planes))])
    sizes = np.array([2] * 12 + [8] * len(boxes) + [4] * len(planes))
    types = np.array([VtkLine.tid] * 12 + [VtkHexahedron.tid] * len(boxes) + [VtkQuad.tid] * len(planes),
                     dtype=np.uint8)
    part = np.array([0] * 12 + list(range(1, len(boxes) + len(planes) + 1)), dtype=np.int32)
    base = str(path)[:-4] if str(path).endswith(".vtu") else str(path)
    written = unstructuredGridToVTK(
        base, *(np.ascontiguousarray(points[:, i]) for i in range(3)),
        connectivity=connectivity.astype(np.int64), offsets=np.cumsum(sizes).astype(np.int64),
        cell_types=types, cellData={"part": part},
    )
    return Path(written)


def _write_points_vtu(base: str, pos: np.ndarray, point_data: dict[str, np.ndarray]) -> None:
    """Write ``base + '.vtu'``: the points, one vertex cell per point, and the point data."""
    n = len(pos)
    cells = {
        "connectivity": np.arange(n, dtype=np.int64),
        "offsets": np.arange(1, n + 1, dtype=np.int64),
        "types": np.full(n, VtkVertex.tid, dtype=np.uint8),
    }
    w = VtkFile(base, VtkUnstructuredGrid)
    w.openGrid()
    w.openPiece(ncells=str(n), npoints=str(n))  # as text: pyevtk rejects an integer 0 (no particles)
    w.openElement("Points")
    _add_header(w, "points", pos)
    w.closeElement("Points")
    w.openElement("Cells")
    for key, value in cells.items():
        _add_header(w, key, value)
    w.closeElement("Cells")
    scalars = next((k for k, v in point_data.items() if v.ndim == 1), None)
    vectors = next((k for k, v in point_data.items() if v.ndim == 2), None)
    if point_data:
        w.openData("Point", scalars=scalars, vectors=vectors)
        for key, value in point_data.items():
            _add_header(w, key, value)
        w.closeData("Point")
    w.closePiece()
    w.closeGrid()
    for value in [pos, *cells.values(), *point_data.values()]:
        _append_block(w, value)
    w.save()


def _add_header(w: VtkFile, name: str, value: np.ndarray) -> None:
    """Declare one array (1 or 3 components) in the XML header of ``w``."""
    w.addHeader(name, value.dtype.name, len(value), 1 if value.ndim == 1 else value.shape[1])


def _append_block(w: VtkFile, value: np.ndarray) -> None:
    """Append one array to the binary section of ``w``: pyevtk's block header, then the values in C order."""
    w.appendHeader(value.dtype.name, len(value), 1 if value.ndim == 1 else value.shape[1])
    w.xml.stream.write(np.ascontiguousarray(value).tobytes())


def _as_points(positions) -> np.ndarray:
    pos = np.asarray(positions)
    if pos.ndim != 2 or pos.shape[1] != 3:
        raise InputError(f"positions have shape {pos.shape}; expected (N, 3)")
    return pos.astype(np.float64, copy=False)


def _as_field(name: str, value, n: int) -> np.ndarray:
    """Check a point field (``(n,)`` or ``(n, 3)``, a VTK-supported dtype) and return it as an array."""
    if not isinstance(name, str) or not _FIELD_NAME.match(name):
        raise InputError(f"field name {name!r}: a non-empty string without <, >, &, or quotes is needed")
    array = np.asarray(value)
    if array.dtype == np.bool_:
        array = array.astype(np.uint8)
    if array.dtype.name not in np_to_vtk:
        raise InputError(f"field {name!r} has dtype {array.dtype}; VTK takes (u)int8-64, float32 or float64")
    if array.shape not in ((n,), (n, 3)):
        raise InputError(f"field {name!r} has shape {array.shape}; expected ({n},) or ({n}, 3)")
    return array


def _plane_square(plane: np.ndarray, size: float) -> np.ndarray:
    """The 4 corners of a square of side ``size`` in the plane ``[px, py, pz, nx, ny, nz]``, centred on its
    point."""
    p, n = plane[:3], plane[3:] / np.linalg.norm(plane[3:])
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(n, helper)
    u /= np.linalg.norm(u)
    w = np.cross(n, u)
    h = 0.5 * size
    return np.array([p - h * u - h * w, p + h * u - h * w, p + h * u + h * w, p - h * u + h * w])


def _box_corners(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The 8 corners of an axis-aligned box in VTK hexahedron order."""
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    return np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0],
                     [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]], dtype=np.float64)


def _file_number(file_name: str, name: str) -> int | None:
    """The number of a file this series wrote (``{name}_NNNNNN.vtu`` in its directory), else None."""
    match = re.fullmatch(re.escape(name) + r"_(\d+)\.vtu", file_name)
    return int(match.group(1)) if match else None
