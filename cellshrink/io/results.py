"""Result files of a sweep: state results (JSON), the metrics table (CSV), checkpoints, dumps.

Functions take the paths they write; the names of a run folder's files are those of
:mod:`cellshrink.io.run_folder`. All writes are atomic (temp file + rename), so a reader sees
either the old or the new file. JSON holds non-finite floats as ``null``. metrics.csv is written by
pandas: floats in their shortest exact form (the same text as ``repr``, so they read back bit for
bit), ``nan`` for a missing value, ``true``/``false`` for ``converged``.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np

from .atomic import atomic_write_text, atomic_writer
from .columns import COLUMNS, names
from .vtk import ParticleFrame, write_pvd, write_vtp, write_vtu

__all__ = ["write_pvd", "write_snapshot", "snapshot_frame", "write_json", "read_json", "read_result",
           "write_checkpoint", "read_checkpoint", "particles_digest", "write_particles", "read_particles",
           "read_pvd", "metrics_rows", "has_fresh", "metrics_text",
           "write_metrics_csv", "read_metrics_csv"]

CHECKPOINT_HASH_KEY = "cellshrink_config_hash"

# metrics.csv: (column, source) in CSV order; the columns, their units and definitions are
# cellshrink.io.columns (source: 'metrics', 'stats', 'result' or 'derived')
METRIC_COLUMNS: tuple[tuple[str, str], ...] = tuple((c.name, c.source) for c in COLUMNS)
# integer columns (written without a decimal point; ``nan`` where missing)
INT_COLUMNS = names(kind="int")
TEXT_COLUMNS = names(kind="text")
# *_norm column -> metric divided by the fresh state's value
NORMALISED = {c.name: c.of for c in COLUMNS if c.of is not None}


def to_jsonable(value: Any) -> Any:
    """Plain JSON types: numpy scalars/arrays → Python, non-finite floats → None."""
    if isinstance(value, Mapping):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_json(path: Path, data: Mapping[str, Any]) -> None:
    """Atomically write ``data`` as indented JSON."""
    atomic_write_text(path, json.dumps(to_jsonable(data), indent=2, allow_nan=False) + "\n")


def read_json(path: Path) -> dict[str, Any]:
    return json.loads(Path(path).read_text(encoding="utf-8"))


def read_result(path: Path) -> dict[str, Any] | None:
    """A state's result file, or None if it is absent or unreadable (unfinished)."""
    try:
        return read_json(path)
    except (OSError, ValueError):
        return None


# ----------------------------------------------------------------------------- checkpoints
def write_checkpoint(path: Path, arrays: Mapping[str, np.ndarray], config_hash: str) -> None:
    """Atomically save engine checkpoint arrays plus the config hash they belong to."""
    with atomic_writer(path, "wb") as fh:
        np.savez(fh, **arrays, **{CHECKPOINT_HASH_KEY: np.array(config_hash)})


def read_checkpoint(path: Path, config_hash: str) -> dict[str, np.ndarray] | None:
    """The checkpoint arrays if the file exists, loads and matches ``config_hash``; else None."""
    try:
        with np.load(path) as data:
            arrays = {k: data[k] for k in data.files}
    except (OSError, ValueError, EOFError):
        return None
    if str(arrays.pop(CHECKPOINT_HASH_KEY, "")) != config_hash:
        return None
    return arrays


# ----------------------------------------------------------------------------- drying-path particles
def particles_digest(arrays: Mapping[str, np.ndarray]) -> str:
    """sha256 of named arrays: names, dtypes, shapes and bytes (not of a file, whose zip headers
    carry a date): equal exactly when the arrays are equal bit for bit."""
    digest = hashlib.sha256()
    for name in sorted(arrays):
        value = np.ascontiguousarray(arrays[name])
        digest.update(f"{name}:{value.dtype.str}:{value.shape};".encode("ascii"))
        digest.update(value.tobytes())
    return digest.hexdigest()


def write_particles(path: Path, arrays: Mapping[str, np.ndarray]) -> str:
    """Atomically save a state's particle arrays (uncompressed .npz, full precision); their digest."""
    arrays = {name: np.asarray(value) for name, value in arrays.items()}
    with atomic_writer(path, "wb") as fh:
        np.savez(fh, **arrays)
    return particles_digest(arrays)


def read_particles(path: Path) -> dict[str, np.ndarray] | None:
    """The arrays of :func:`write_particles`, or None if the file is absent or unreadable."""
    try:
        with np.load(path, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile):
        return None


# ----------------------------------------------------------------------------- particle dumps
def snapshot_frame(snapshot) -> ParticleFrame:
    """A :class:`ParticleFrame` of an engine Snapshot with the dump arrays of the output layout."""
    velocity = np.asarray(snapshot.velocities, dtype=np.float64)
    return ParticleFrame(
        points=snapshot.positions,
        point_data={
            "type": np.asarray(snapshot.types, dtype=np.int32),
            "id": np.asarray(snapshot.ids, dtype=np.int64),
            "mass": np.asarray(snapshot.masses, dtype=np.float64),
            "density": np.asarray(snapshot.densities, dtype=np.float64),
            "pressure": np.asarray(snapshot.pressures, dtype=np.float64),
            "velocity": velocity,
            "speed": np.linalg.norm(velocity, axis=1),
        },
        triangles=snapshot.triangles,
        time=float(snapshot.time),
    )


def write_snapshot(vtu_path: Path, vtp_path: Path, snapshot) -> None:
    """Write the particles + wall triangles as .vtu and the particles as .vtp, atomically."""
    frame = snapshot_frame(snapshot)
    write_vtu(vtu_path, frame)
    write_vtp(vtp_path, frame)


# ----------------------------------------------------------------------------- pvd
def read_pvd(path: Path) -> list[tuple[float, str]]:
    """(time, file) entries of a ParaView collection; [] if missing or unreadable."""
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError):
        return []
    return [(float(ds.get("timestep", "0")), ds.get("file", "")) for ds in root.iter("DataSet")]


# ----------------------------------------------------------------------------- metrics.csv
def metrics_rows(results: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """One row per result (sorted by state_index), normalised by the fresh (nominal 1.0) state.

    Without the fresh state among ``results`` the rows are still made: ``x_over_x0`` and the
    ``*_norm`` columns are then NaN (see :func:`has_fresh`).
    """
    results = sorted(results, key=lambda r: r["state_index"])
    fresh = next((r for r in results if float(r["state_nominal"]) == 1.0), None)

    def number(value: Any) -> Any:
        return math.nan if value is None else value

    fresh_metrics = {k: number(v) for k, v in fresh["metrics"].items()} if fresh is not None else {}
    rows = []
    for result in results:
        metrics = {k: number(v) for k, v in result["metrics"].items()}
        stats = {k: number(v) for k, v in result["stats"].items()}
        row: dict[str, Any] = {}
        for column, source in METRIC_COLUMNS:
            if source == "result":
                row[column] = result.get(column)
            elif source == "stats":
                row[column] = stats.get(column, math.nan)
            elif source == "metrics":
                row[column] = metrics.get(column, math.nan)
        row["x_over_x0"] = _ratio(metrics.get("fluid_mass_kg"), fresh_metrics.get("fluid_mass_kg"))
        for column, metric in NORMALISED.items():
            row[column] = _ratio(metrics.get(metric), fresh_metrics.get(metric))
        rows.append(row)
    return rows


def has_fresh(results: Iterable[Mapping[str, Any]]) -> bool:
    """True if the fresh state (nominal 1.0) is among ``results``."""
    return any(float(r["state_nominal"]) == 1.0 for r in results)


def _ratio(value, reference) -> float:
    try:
        return float(value) / float(reference)
    except (TypeError, ValueError, ZeroDivisionError):
        return math.nan


def metrics_text(rows: list[dict[str, Any]]) -> str:
    """metrics.csv text of ``rows`` (from :func:`metrics_rows`), written by pandas.

    pandas writes a float64 column's values in their shortest round-trip form, which is the text
    of ``repr`` (so the file reads back bit for bit and matches files written before pandas did
    this); integers without a decimal point, NaN as ``nan``, ``converged`` as true/false.
    """
    import pandas as pd

    columns = [name for name, _ in METRIC_COLUMNS]
    frame = pd.DataFrame([{c: row.get(c) for c in columns} for row in rows], columns=columns)
    for column in columns:
        values = frame[column]
        if column == "converged":
            frame[column] = ["" if v is None else ("true" if v else "false") for v in values]
        elif column in TEXT_COLUMNS:
            frame[column] = ["" if v is None else str(v) for v in values]
        elif column in INT_COLUMNS:
            frame[column] = pd.array([None if _missing(v) else int(v) for v in values], dtype="Int64")
        else:
            frame[column] = pd.array([math.nan if v is None else float(v) for v in values], dtype="float64")
    buffer = io.StringIO()
    frame.to_csv(buffer, index=False, lineterminator="\n", float_format=None, na_rep="nan")
    return buffer.getvalue()


def _missing(value: Any) -> bool:
    return value is None or (isinstance(value, float) and math.isnan(value))


def write_metrics_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    """Atomically write ``rows`` (from :func:`metrics_rows`) with full-precision floats."""
    atomic_write_text(path, metrics_text(rows))


def read_metrics_csv(path: Path):
    """metrics.csv as a pandas DataFrame (converged parsed as bool)."""
    import pandas as pd

    frame = pd.read_csv(path)
    if "converged" in frame:
        frame["converged"] = frame["converged"].astype(str).str.lower() == "true"
    return frame
