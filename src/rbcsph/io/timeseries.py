"""CSV time series (one row per output time): energies, dam-break front position, particle counts, ...

File layout (comma-separated, ``\\n`` line ends)::

    # optional comment lines, e.g. units: time [s], front [m]
    time,front,height
    0.0,0.2,0.4
    0.001,0.2001,0.3999

The first line that is not a comment is the header; every later line is a row (``#`` lines are skipped
anywhere). Floats are written with ``repr`` (shortest text that reads back to the same float64), so a
written value is read back bit for bit. Values are the caller's SI units. Each row is flushed as it is
written, so a killed run keeps every row it wrote; a partial last line (a kill during a write) is dropped on
resume and ignored by :func:`read_timeseries` (a last line with too few values).
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from rbcsph.errors import InputError


class TimeSeriesWriter:
    """Write rows of a CSV time series, one flushed line per :meth:`write_row`; usable as a context manager.

    ``append=False`` starts a new file (``comments`` become ``# `` lines above the header). ``append=True``
    continues an existing file with the same columns (its comments are kept), first dropping the rows whose
    time is larger than ``resume_time`` (when given); a missing or empty file is started as new.
    ``time_column`` names the time column (default: the first column).
    """

    def __init__(
        self,
        path: str | os.PathLike,
        columns: Sequence[str],
        append: bool = False,
        resume_time: float | None = None,
        comments: Sequence[str] = (),
        time_column: str | None = None,
    ) -> None:
        self.path = Path(path)
        self.columns = [str(c) for c in columns]
        if not self.columns or len(set(self.columns)) != len(self.columns):
            raise InputError(f"time series columns {self.columns}: need at least one, all different")
        self.time_column = self.columns[0] if time_column is None else time_column
        if self.time_column not in self.columns:
            raise InputError(f"time column {self.time_column!r} is not one of the columns {self.columns}")
        if append and self.path.exists() and self.path.stat().st_size > 0:
            self._rewrite(resume_time)
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            lines = [f"# {line}\n" for c in comments for line in str(c).splitlines()]
            self.path.write_text("".join(lines) + _csv_line(self.columns))
        self._file = open(self.path, "a", newline="")

    def write_row(self, row: dict | Sequence) -> None:
        """Append one row: a mapping with exactly the columns as keys, or a sequence in column order."""
        if isinstance(row, dict):
            missing = [c for c in self.columns if c not in row]
            extra = [k for k in row if k not in self.columns]
            if missing or extra:
                raise InputError(f"time series row: missing columns {missing}, unknown columns {extra}")
            values = [row[c] for c in self.columns]
        else:
            values = list(row)
            if len(values) != len(self.columns):
                raise InputError(f"time series row has {len(values)} values for {len(self.columns)} columns")
        self._file.write(_csv_line([_text(v) for v in values]))
        self._file.flush()

    def truncate_after(self, time: float) -> None:
        """Drop the rows already written whose time is larger than ``time``."""
        self._file.close()
        self._rewrite(time)
        self._file = open(self.path, "a", newline="")

    def close(self) -> None:
        """Close the file (safe to call twice)."""
        self._file.close()

    def __enter__(self) -> TimeSeriesWriter:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def _rewrite(self, resume_time: float | None) -> None:
        """Keep the comments, header and complete rows with time <= ``resume_time``; replace the file."""
        comments, header, rows = _parse(self.path)
        if header != self.columns:
            raise InputError(f"{self.path} has columns {header}, not {self.columns}; cannot append")
        t = header.index(self.time_column)
        if resume_time is not None:
            rows = [r for r in rows if _time(r[t], self.path) <= resume_time]
        text = "".join(f"{c}\n" for c in comments) + _csv_line(header) + "".join(_csv_line(r) for r in rows)
        temporary = self.path.with_name(f".{self.path.name}.tmp")
        temporary.write_text(text)
        os.replace(temporary, self.path)


def read_timeseries(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """The columns of a CSV time series: int64 if every value is an integer, else float64, else text."""
    _, header, rows = _parse(Path(path))
    columns = list(zip(*rows)) if rows else [()] * len(header)
    return {name: _column_array(values) for name, values in zip(header, columns)}


def _parse(path: Path) -> tuple[list[str], list[str], list[list[str]]]:
    """``(comment lines, header, rows)`` of a CSV time series; a partial last line is dropped."""
    try:
        text = path.read_text()
    except OSError as error:
        raise InputError(f"cannot read time series {path}: {error}") from None
    lines = text.splitlines(keepends=True)
    comments = [line.rstrip("\n") for line in lines if line.startswith("#")]
    data = [line for line in lines if not line.startswith("#") and line.strip()]
    if not data:
        raise InputError(f"time series {path} has no header line")
    records = list(csv.reader(data))
    header, rows = records[0], records[1:]
    if rows and len(rows[-1]) != len(header):
        rows = rows[:-1]  # partial last line: the run was killed while writing it
    for number, row in enumerate(rows, start=1):
        if len(row) != len(header):
            raise InputError(f"time series {path}: data row {number} has {len(row)} values, not {len(header)}")
    return comments, header, rows


def _time(text: str, path: Path) -> float:
    try:
        return float(text)
    except ValueError:
        raise InputError(f"time series {path}: time value {text!r} is not a number") from None


def _column_array(values: Sequence[str]) -> np.ndarray:
    if not values:
        return np.zeros(0)
    for kind in (np.int64, np.float64):
        try:
            return np.array([kind(v) for v in values], dtype=kind)
        except ValueError:
            pass
    return np.array(values, dtype=str)


def _text(value) -> str:
    """One value as CSV text: floats with ``repr`` (round-trips exactly), NumPy scalars as Python values."""
    if isinstance(value, np.generic):
        value = value.item()
    return repr(value) if isinstance(value, float) else str(value)


def _csv_line(values: Sequence[str]) -> str:
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerow(values)
    return buffer.getvalue()
