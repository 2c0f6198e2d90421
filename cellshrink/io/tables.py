"""Reading the tables a figure draws: a sweep's ``metrics.csv`` and experimental CSV files.

Every problem is a ``ValueError`` with one line naming the file and the column or value; the
experimental CSV format is described in ``data/experiments/README.md`` (a template is
``data/experiments/template.csv``). Lines whose first character (after blanks) is ``#`` are comments.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from .columns import MEASURED
from .run_folder import METRICS_CSV, RunFolder

#: Columns of ``metrics.csv`` the figure needs (the file may carry more).
METRICS_REQUIRED_COLUMNS = (
    "x_over_x0",
    "converged",
    "area_section_norm",
    "area_surface_norm",
    "diameter_norm",
    "perimeter_norm",
    "turgor_pa",
)

#: Allowed values of the ``metric`` column of an experimental CSV: every measured or derived
#: column of metrics.csv (shape, size, pressure, mass; run statistics aside).
EXPERIMENT_METRICS = MEASURED
EXPERIMENT_REQUIRED_COLUMNS = ("x_over_x0", "metric", "value", "source")

_TRUE_STRINGS = {"true", "1", "yes", "t", "y"}
_FALSE_STRINGS = {"false", "0", "no", "f", "n"}


@dataclass(frozen=True)
class Sweep:
    """One sweep directory, read and validated."""

    directory: Path
    label: str
    data: pd.DataFrame  # sorted by x_over_x0; ``converged`` is bool
    x_source: str = "measured"  # 'nominal' when the sweep has no fresh state (x_over_x0 is NaN)
    warnings: list[str] = field(default_factory=list)


def _without_comments(text: str) -> str:
    return "".join(line for line in text.splitlines(keepends=True) if not line.lstrip().startswith("#"))

def _read_csv(path: Path) -> pd.DataFrame:
    if not path.is_file():
        raise ValueError(f"{path}: file not found")
    try:
        text = _without_comments(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ValueError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a UTF-8 text file") from None
    try:
        df = pd.read_csv(io.StringIO(text), skipinitialspace=True)
    except pd.errors.EmptyDataError:
        raise ValueError(f"{path}: file is empty") from None
    except (pd.errors.ParserError, UnicodeDecodeError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ValueError(f"{path}: not a readable CSV file ({first})") from None
    df.columns = [str(c).strip() for c in df.columns]
    return df


def _require_columns(df: pd.DataFrame, required, path: Path) -> None:
    missing = [c for c in required if c not in df.columns]
    if missing:
        names = ", ".join(repr(c) for c in missing)
        raise ValueError(f"{path}: missing column(s) {names}")


def _numeric_column(df: pd.DataFrame, column: str, path: Path, allow_blank: bool) -> pd.Series:
    """``df[column]`` as float; non-numeric entries raise, blanks raise unless allowed."""
    raw = df[column]
    values = pd.to_numeric(raw, errors="coerce").astype(float)
    blank = raw.isna() | (raw.astype(str).str.strip() == "")
    bad = values.isna() & ~blank
    if bad.any():
        i = int(np.flatnonzero(bad.to_numpy())[0])
        raise ValueError(
            f"{path}: column {column!r} has non-numeric value {raw.iloc[i]!r} (data row {i + 1})"
        )
    if not allow_blank and blank.any():
        i = int(np.flatnonzero(blank.to_numpy())[0])
        raise ValueError(f"{path}: column {column!r} is empty in data row {i + 1}")
    return values


def _bool_column(df: pd.DataFrame, column: str, path: Path) -> pd.Series:
    def parse(i: int, v) -> bool:
        if isinstance(v, (bool, np.bool_)):
            return bool(v)
        if isinstance(v, (int, float, np.integer, np.floating)) and not (
            isinstance(v, float) and math.isnan(v)
        ):
            if v in (0, 1):
                return bool(v)
        s = str(v).strip().lower()
        if s in _TRUE_STRINGS:
            return True
        if s in _FALSE_STRINGS:
            return False
        raise ValueError(
            f"{path}: column {column!r} has value {v!r} in data row {i + 1}, expected true/false"
        )

    return pd.Series([parse(i, v) for i, v in enumerate(df[column])], index=df.index, dtype=bool)


def _sweep_label(directory: Path) -> str:
    folder = RunFolder(directory)
    if not folder.is_run_folder():
        return directory.resolve().name or str(directory)
    cfg = folder.config()  # RunFolderError, a ValueError naming the file, if it is unreadable
    food = cfg.get("food")
    if isinstance(food, str) and food.strip():
        return food.strip()
    return directory.resolve().name or str(directory)


def read_sweep(directory: Path, columns: tuple[str, ...] | list[str] = METRICS_REQUIRED_COLUMNS) -> Sweep:
    """Read and validate ``directory/metrics.csv`` (``columns`` must be there); label it by the food
    in its config.

    A partial sweep without the fresh state has NaN ``x_over_x0``: its rows are then placed at their
    nominal X/X0 (``state_nominal``), with a warning; rows without any X/X0 are left out.
    """
    directory = Path(directory)
    if not directory.is_dir():
        raise ValueError(f"{directory}: sweep directory not found")
    path = directory / METRICS_CSV
    if not path.is_file():
        raise ValueError(f"{directory}: no {METRICS_CSV} in sweep directory")
    df = _read_csv(path)
    required = list(dict.fromkeys(["x_over_x0", "converged", *columns]))
    _require_columns(df, required, path)
    if df.empty:
        raise ValueError(f"{path}: no data rows (no state has finished)")
    out = pd.DataFrame(index=df.index)
    # Metric columns may be blank (NaN) for a state that failed to measure; they are simply not drawn.
    for column in required:
        if column != "converged":
            out[column] = _numeric_column(df, column, path, allow_blank=True)
    out["converged"] = _bool_column(df, "converged", path)
    warnings, x_source = [], "measured"
    if out["x_over_x0"].isna().all() and "state_nominal" in df.columns:
        out["x_over_x0"] = _numeric_column(df, "state_nominal", path, allow_blank=True)
        x_source = "nominal"
        warnings.append(f"warning: {path}: no fresh state, so the states are drawn at their nominal X/X0 and the "
                        "normalised (*_norm) values are missing")
    if out["x_over_x0"].isna().any():
        n = int(out["x_over_x0"].isna().sum())
        warnings.append(f"warning: {path}: {n} row(s) without X/X0 are not drawn")
        out = out[out["x_over_x0"].notna()]
    if out.empty:
        raise ValueError(f"{path}: no row has a value of x_over_x0 or state_nominal")
    out = out.sort_values("x_over_x0", kind="stable").reset_index(drop=True)
    return Sweep(directory=directory, label=_sweep_label(directory), data=out, x_source=x_source,
                 warnings=warnings)


def read_experiment(path: Path) -> pd.DataFrame:
    """Read and validate an experimental CSV (``x_over_x0, metric, value[, std], source``).

    Returns a DataFrame with exactly those five columns: floats for ``x_over_x0``, ``value``
    and ``std`` (NaN where no spread is given), stripped strings for ``metric`` and
    ``source``.  Any problem raises ``ValueError`` naming the file and the column or value.
    """
    path = Path(path)
    df = _read_csv(path)
    _require_columns(df, EXPERIMENT_REQUIRED_COLUMNS, path)
    if df.empty:
        raise ValueError(f"{path}: no data rows")

    out = pd.DataFrame(index=df.index)
    out["x_over_x0"] = _numeric_column(df, "x_over_x0", path, allow_blank=False)
    for i, x in enumerate(out["x_over_x0"]):
        if not math.isfinite(x) or x < 0.0:
            raise ValueError(f"{path}: column 'x_over_x0' has invalid value {x!r} (data row {i + 1})")

    metric = df["metric"].astype("string").str.strip()
    for i, m in enumerate(metric):
        if pd.isna(m) or m not in EXPERIMENT_METRICS:
            allowed = ", ".join(EXPERIMENT_METRICS)
            shown = "" if pd.isna(m) else m
            raise ValueError(
                f"{path}: column 'metric' has unknown value {shown!r} (data row {i + 1}); "
                f"allowed: {allowed}"
            )
    out["metric"] = metric.astype(str)

    out["value"] = _numeric_column(df, "value", path, allow_blank=False)
    for i, v in enumerate(out["value"]):
        if not math.isfinite(v):
            raise ValueError(f"{path}: column 'value' has invalid value {v!r} (data row {i + 1})")

    if "std" in df.columns:
        std = _numeric_column(df, "std", path, allow_blank=True)
        for i, s in enumerate(std):
            if not math.isnan(s) and (not math.isfinite(s) or s < 0.0):
                raise ValueError(f"{path}: column 'std' has invalid value {s!r} (data row {i + 1})")
    else:
        std = pd.Series(np.nan, index=df.index, dtype=float)
    out["std"] = std

    source = df["source"].astype("string").str.strip()
    for i, s in enumerate(source):
        if pd.isna(s) or s == "":
            raise ValueError(f"{path}: column 'source' is empty in data row {i + 1}")
    out["source"] = source.astype(str)
    return out.reset_index(drop=True)


