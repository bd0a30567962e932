"""The on-disk record of a run: ``record.h5``, written chunk by chunk while the run goes.

Format: one HDF5 file, one dataset per named signal (the names of :mod:`teleop_sim.engine.record`:
``/master.q`` is an (N, n) float64 dataset, ``/t`` (N,)), chunked along time with the run's
chunk of ticks as the HDF5 chunk, and a group ``/geometry`` (``t``, ``xpos``, ``xquat``: body
poses for the 3D scene). Attributes of the root: ``schema`` ("teleop-sim-record/1"),
``scenario``, ``dt``, ``ticks`` and the evaluation inputs (``T1``, ``T2``, ``position_scale``,
``force_scale``, ``completion_time``).

Why HDF5 (h5py) rather than zarr v3: one file per run that MATLAB reads with ``h5read`` (no
toolbox), as do h5py, Dask (``da.from_array(h5py.File(...)["slave.q"])``) and every HDF5 tool;
appending a chunk is one ``resize`` + write, with no directory of small files; h5py is a
binary wheel with no further dependencies. zarr would add a storage library and a directory
tree per run for no feature this record needs (one writer, appends along time).

Reading back: :func:`teleop_sim.load_run` (:func:`teleop_sim.engine.result.load_run`) returns a
:class:`~teleop_sim.engine.result.Result` whose ``arrays`` (:class:`LazySignals`) read each dataset
only when it is asked for.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

SCHEMA = "teleop-sim-record/1"
RECORD_FILE = "record.h5"


class H5Sink:
    """Appends each chunk's signals to ``path`` (HDF5), so memory stays one chunk's worth."""

    def __init__(self, path: str | Path, *, chunk_ticks: int, attrs: dict[str, Any]) -> None:
        import h5py

        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        # every append flushes, so a failed write is raised (once) by append; HDF5's retries
        # of it when objects are released are dropped (see abort)
        _silence_failed_flushes()
        # no chunk cache: each append writes whole chunks once (with HDF5's default cache the
        # written chunks stayed in memory — measured ~1 byte of RSS per byte written)
        self._file = h5py.File(self.path, "w", rdcc_nbytes=0)
        self._fd = int(self._file.id.get_vfd_handle())  # the OS file (sec2 driver)
        self._file.attrs["schema"] = SCHEMA
        for key, value in attrs.items():
            self._file.attrs[key] = value
        self._geo = self._file.create_group("geometry")
        self._rows = int(chunk_ticks)
        self._datasets: dict[tuple[str, str], Any] = {}
        self.n = 0

    def _append(self, group, name: str, arr: np.ndarray) -> None:
        arr = np.asarray(arr, dtype=float)
        ds = self._datasets.get((group.name, name))
        if ds is None:
            # the run's chunk of ticks per HDF5 chunk, at most 128 Ki values (1 MiB)
            width = max(1, int(np.prod(arr.shape[1:])))
            chunks = (max(1, min(self._rows, (1 << 17) // width)), *arr.shape[1:])
            ds = group.create_dataset(name, shape=(0, *arr.shape[1:]),
                                      maxshape=(None, *arr.shape[1:]), dtype="f8",
                                      chunks=chunks)
            self._datasets[(group.name, name)] = ds
        start = ds.shape[0]
        ds.resize(start + arr.shape[0], axis=0)
        ds[start:] = arr

    def append(self, signals: dict[str, np.ndarray], geometry: dict[str, np.ndarray]) -> None:
        """Write one chunk and flush it to the file (so a failed write — a full disk — is an
        error here, an ``OSError``, and the file on disk is readable while the run goes)."""
        try:
            for name, arr in signals.items():
                self._append(self._file, name, arr)
            for name, arr in geometry.items():
                self._append(self._geo, name, arr)
            self._file.flush()
        except (OSError, RuntimeError) as exc:
            self.abort()
            raise OSError(getattr(exc, "errno", None) or 0, _write_error(exc)) from None
        self.n += signals["t"].shape[0]

    def abort(self) -> None:
        """Close the file after a failed write, whatever state it is in.

        HDF5 retries the failed flush whenever one of the file's objects is released, and
        h5py reports each retry as an "exception ignored" on stderr; the failure is reported
        once, by the caller, so those repeats of it are dropped.
        """
        # the file is being discarded: point its descriptor at /dev/null first, so that HDF5's
        # close (and its clean-up at exit, which would otherwise crash on the unflushable
        # file) succeeds
        try:
            null = os.open(os.devnull, os.O_WRONLY)
            os.dup2(null, self._fd)
            os.close(null)
        except OSError:
            pass
        self._datasets.clear()
        try:
            self._file.close()
        except Exception:  # nothing more to save
            pass

    def truncate(self, n: int) -> None:
        for name, ds in self._file.items():
            if name != "geometry":
                ds.resize(min(ds.shape[0], n), axis=0)
        self.n = min(self.n, n)

    def close(self, geometry_rows: int, attrs: dict[str, Any]) -> None:
        """End of the run: trim the geometry, write the run's attributes, close the file."""
        if not self._file.id.valid:
            return
        try:
            for ds in self._geo.values():
                ds.resize(min(ds.shape[0], geometry_rows), axis=0)
            for key, value in attrs.items():
                self._file.attrs[key] = value
            self._datasets.clear()
            self._file.close()
        except (OSError, RuntimeError) as exc:
            self.abort()
            raise OSError(getattr(exc, "errno", None) or 0, _write_error(exc)) from None

    def arrays(self) -> Mapping[str, np.ndarray]:
        return LazySignals(self.path)

    def geometry(self) -> Mapping[str, np.ndarray]:
        return LazySignals(self.path, "geometry")


def _silence_failed_flushes() -> None:
    """Drop HDF5's repeats of a failed write (h5py prints them from object deallocation,
    through ``sys.excepthook`` and ``sys.unraisablehook``); they carry "file write failed"."""
    if getattr(sys.unraisablehook, "_teleop_sim", False):
        return
    unraisable, excepthook = sys.unraisablehook, sys.excepthook

    def on_unraisable(u) -> None:
        if "file write failed" not in str(u.exc_value):
            unraisable(u)

    def on_except(kind, value, tb) -> None:
        if "file write failed" not in str(value):
            excepthook(kind, value, tb)

    on_unraisable._teleop_sim = True  # type: ignore[attr-defined]
    sys.unraisablehook = on_unraisable
    sys.excepthook = on_except


def _write_error(exc: BaseException) -> str:
    """The OS reason inside an HDF5 write error ('File too large', 'No space left ...')."""
    text = str(exc)
    marker = "error message = '"
    if marker in text:
        return text.split(marker, 1)[1].split("'", 1)[0]
    return getattr(exc, "strerror", None) or text


class LazySignals(Mapping):
    """Named datasets of a ``record.h5`` (or its ``geometry`` group), read on access.

    ``signals["slave.q"]`` reads that dataset into an array (and caches nothing: ask once);
    ``signals.dataset("slave.q")`` gives the open h5py dataset for slicing a long run.
    """

    def __init__(self, path: str | Path, group: str = "/") -> None:
        import h5py

        self.path = Path(path)
        self.group = group
        with h5py.File(self.path, "r") as f:
            g = f[group]
            self._names = [n for n in g if isinstance(g[n], h5py.Dataset)]
        self._file = None

    def _open(self):
        import h5py

        if self._file is None or not self._file.id.valid:
            self._file = h5py.File(self.path, "r")
        return self._file[self.group]

    def dataset(self, name: str):
        """The h5py dataset of a signal (slice it: ``ds[k0:k1]``)."""
        if name not in self._names:
            raise KeyError(name)
        return self._open()[name]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.dataset(name)[()]

    def __iter__(self) -> Iterator[str]:
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)

    def __contains__(self, name: object) -> bool:
        return name in self._names

    def shape(self, name: str) -> tuple[int, ...]:
        return tuple(self.dataset(name).shape)

    def __getstate__(self) -> dict:  # picklable (process pools): reopened on first access
        return {"path": self.path, "group": self.group, "_names": self._names, "_file": None}
