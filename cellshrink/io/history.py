"""A state's time series, ``history.csv``: how the state settled.

The engine samples its run every 20 steps (:class:`cellshrink.engine.callbacks.History`: keys
``t, turgor, pressure_interior, volume, mass, v_rms, dt, limiter``). This module writes those
samples as a CSV with one column per key, named with its SI unit, and reads it back. Floats are
written in their shortest exact form (``repr``: an exact round trip, the same text pandas writes
for metrics.csv); a value the engine could not measure (no interior particle yet) is ``nan``.

Writing needs no pandas (the sweep writes the history at every checkpoint, in the worker
processes); reading (figures) returns a DataFrame. Every problem reading a file is a one-line
``ValueError`` naming the file.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Mapping

from .atomic import atomic_write_text

#: engine history key -> history.csv column (SI unit in the name), in column order
HISTORY_COLUMNS: dict[str, str] = {
    "t": "time_s",
    "turgor": "turgor_pa",
    "pressure_interior": "pressure_interior_pa",
    "volume": "volume_m3",
    "mass": "fluid_mass_kg",
    "v_rms": "v_rms_m_s",
    "dt": "dt_s",
    "limiter": "dt_limiter",
}
#: what each column is (docs/outputs.md and the figure labels)
HISTORY_MEANINGS: dict[str, str] = {
    "time_s": "simulated time since the state's start",
    "turgor_pa": "turgor: the fluid's mean load on the wall",
    "pressure_interior_pa": "mean SPH pressure of the fluid particles more than 2.5 h from the wall",
    "volume_m3": "volume enclosed by the wall",
    "fluid_mass_kg": "total fluid (sap) mass",
    "v_rms_m_s": "root-mean-square particle speed",
    "dt_s": "time step",
    "dt_limiter": "the criterion that set the time step",
}


HEADER = ",".join(HISTORY_COLUMNS.values())


def history_lines(history: Mapping) -> list[str]:
    """The data lines of the engine's history arrays (one per sample, no newline)."""
    n = len(history.get("t", ()))
    columns = []
    for key in HISTORY_COLUMNS:
        values = history.get(key)
        if values is None or len(values) != n:
            raise ValueError(f"history: key {key!r} missing or not {n} samples long")
        columns.append([str(v) for v in values] if key == "limiter" else [repr(float(v)) for v in values])
    return [",".join(row) for row in zip(*columns)]


def _time(line: str) -> float:
    return float(line.split(",", 1)[0])


def earlier_lines(path: Path, t_max: float) -> list[str]:
    """The data lines of an existing history.csv up to simulated time ``t_max`` (a checkpoint's);
    [] when there is no readable file with the expected header."""
    try:
        lines = Path(path).read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError):
        return []
    if not lines or lines[0] != HEADER:
        return []
    kept = []
    for line in lines[1:]:
        try:
            if _time(line) <= t_max:
                kept.append(line)
        except ValueError:  # a damaged line: keep what came before it
            break
    return kept


def join_lines(earlier: list[str], later: list[str]) -> list[str]:
    """``earlier`` lines (a resumed state's history before its checkpoint) followed by ``later``.

    Lines of ``earlier`` at or after ``later``'s first time are dropped, so a history that
    already covers the resumed part is never doubled."""
    if later and earlier:
        first = _time(later[0])
        earlier = [line for line in earlier if _time(line) < first]
    return list(earlier) + list(later)


def history_text(lines: list[str]) -> str:
    """history.csv text: the header of the columns, then ``lines``."""
    return "\n".join([HEADER, *lines]) + "\n"


def write_history(path: Path, lines: list[str]) -> None:
    """Atomically write history.csv with the data ``lines``."""
    atomic_write_text(path, history_text(lines))


def read_history(path: Path) -> pd.DataFrame:
    """history.csv as a DataFrame (float columns, ``dt_limiter`` as text), sorted by time."""
    import numpy as np
    import pandas as pd

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: file not found")
    try:
        frame = pd.read_csv(path)
    except pd.errors.EmptyDataError:
        raise ValueError(f"{path}: file is empty") from None
    except (pd.errors.ParserError, UnicodeDecodeError) as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise ValueError(f"{path}: not a readable CSV file ({first})") from None
    missing = [c for c in HISTORY_COLUMNS.values() if c not in frame.columns]
    if missing:
        raise ValueError(f"{path}: missing column(s) {', '.join(missing)}; expected the columns "
                         f"{', '.join(HISTORY_COLUMNS.values())}")
    for column in list(HISTORY_COLUMNS.values())[:-1]:
        values = pd.to_numeric(frame[column], errors="coerce")
        bad = values.isna() & frame[column].notna()
        if bad.any():
            i = int(np.flatnonzero(bad.to_numpy())[0])
            raise ValueError(f"{path}: column {column!r} has non-numeric value {frame[column].iloc[i]!r} "
                             f"(data row {i + 1})")
        frame[column] = values.astype(float)
    frame["dt_limiter"] = frame["dt_limiter"].astype(str)
    times = frame["time_s"].to_numpy()
    if not all(math.isfinite(t) for t in times):
        raise ValueError(f"{path}: column 'time_s' has a missing or non-finite value")
    return frame.sort_values("time_s", kind="stable").reset_index(drop=True)
