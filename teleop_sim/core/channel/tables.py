"""Numeric CSV tables shared by delay traces (``trace`` delay) and force profiles (``csv``).

Format: comma-separated numbers, one row per sample; blank lines and lines starting with ``#``
are ignored; a first non-comment line that is not numeric is taken as a header and skipped.
Every row must have the same number of columns and every value must be finite; the file must
be UTF-8 text of at most :data:`MAX_DATA_FILE_BYTES`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from teleop_sim.core.errors import ConfigError

# a data file this large is not a delay trace or a force profile someone meant to load (a
# 1 ms trace of a 1000 s run is ~20 MB of text); refuse it before reading it into memory
MAX_DATA_FILE_BYTES = 100_000_000


def resolve_data_file(file: str | Path, base_dir: Path | None, *, what: str) -> Path:
    """Absolute path of a data file named in a scenario.

    A relative ``file`` is taken relative to ``base_dir`` (the scenario file's folder), or to the
    current working directory when ``base_dir`` is None. Raises :class:`ConfigError` if it does
    not exist.
    """
    path = Path(file).expanduser()
    if not path.is_absolute():
        path = (Path(base_dir) if base_dir is not None else Path.cwd()) / path
    if not path.is_file():
        where = f"relative to {base_dir}" if base_dir is not None else "relative to the cwd"
        raise ConfigError(f"{what}: file '{file}' not found ({where}: {path})")
    return path


def _parse_row(cells: list[str]) -> list[float] | None:
    try:
        return [float(c) for c in cells]
    except ValueError:
        return None


def read_numeric_csv(path: Path, *, what: str, min_columns: int = 2) -> np.ndarray:
    """Read ``path`` into a float array of shape (n_rows, n_columns).

    Raises :class:`ConfigError` naming the file and row for: no data rows, ragged rows, fewer
    than ``min_columns`` columns, a non-numeric cell after the header, NaN or infinite values.
    """
    rows: list[list[float]] = []
    header_allowed = True
    size = Path(path).stat().st_size
    if size > MAX_DATA_FILE_BYTES:
        raise ConfigError(f"{what}: {path} is {size / 1e6:.1f} MB; expected a CSV table of at "
                          f"most {MAX_DATA_FILE_BYTES / 1e6:g} MB")
    try:
        text = Path(path).read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{what}: {path} is not a text CSV file (byte {exc.start} is not "
                          "valid UTF-8); expected comma-separated numbers") from None
    if "\x00" in text:
        raise ConfigError(f"{what}: {path} holds NUL bytes (a binary file?); expected "
                          "comma-separated numbers")
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        cells = [c.strip() for c in line.split(",")]
        values = _parse_row(cells)
        if values is None:
            if header_allowed:
                header_allowed = False
                continue
            raise ConfigError(
                f"{what}: {path} line {lineno}: expected {len(cells)} numbers, found {line!r}"
            )
        header_allowed = False
        if rows and len(values) != len(rows[0]):
            raise ConfigError(
                f"{what}: {path} line {lineno}: {len(values)} columns, expected "
                f"{len(rows[0])} like the first data row"
            )
        if not all(math.isfinite(v) for v in values):
            raise ConfigError(f"{what}: {path} line {lineno}: non-finite value in {line!r}")
        rows.append(values)
    if not rows:
        raise ConfigError(f"{what}: {path} holds no data rows")
    table = np.asarray(rows, dtype=float)
    if table.shape[1] < min_columns:
        raise ConfigError(
            f"{what}: {path} has {table.shape[1]} column(s); expected at least {min_columns}"
        )
    return table


def check_increasing(times: np.ndarray, *, what: str) -> None:
    """Raise :class:`ConfigError` unless ``times`` (shape (n,)) is strictly increasing."""
    if times.size > 1:
        steps = np.diff(times)
        bad = np.flatnonzero(steps <= 0.0)
        if bad.size:
            i = int(bad[0]) + 1
            raise ConfigError(
                f"{what}: times must be strictly increasing; data row {i + 1} (t = "
                f"{float(times[i])}) does not come after data row {i} (t = {float(times[i - 1])})"
            )
