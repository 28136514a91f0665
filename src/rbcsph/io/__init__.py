"""Output and restart files: ParaView series (``vtk``), HDF5 snapshots (``hdf5``), CSV time series (``timeseries``)."""

from rbcsph.io.hdf5 import SnapshotFile, read_series
from rbcsph.io.timeseries import TimeSeriesWriter, read_timeseries
from rbcsph.io.vtk import ParaViewSeries, read_pvd, write_walls_vtk

__all__ = [
    "ParaViewSeries",
    "SnapshotFile",
    "TimeSeriesWriter",
    "read_pvd",
    "read_series",
    "read_timeseries",
    "write_walls_vtk",
]
