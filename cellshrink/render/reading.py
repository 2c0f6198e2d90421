"""Reading a cellshrink ``.vtu`` dump into the arrays the pictures need (a run folder's states
and their dumps are found by :class:`cellshrink.io.run_folder.RunFolder`)."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..metrics import volume_centroid

_UM = 1e6  # metres -> micrometres
_KPA = 1e-3  # pascals -> kilopascals


@dataclass(frozen=True, eq=False)
class StateDump:
    """The arrays of one dump that the pictures need (SI units).

    ``points`` (N, 3) m; ``type`` (N,) int, 0 fluid / 1 wall; ``pressure`` (N,) Pa;
    ``triangles`` (F, 3) int64, indices into ``points`` (the wall mesh, outward);
    ``spacing`` the fluid particle spacing in m (median of (m/rho)^(1/3) over the fluid,
    else (wall volume / fluid count)^(1/3)); ``time`` the dump's TimeValue in s.
    """

    path: Path
    points: np.ndarray
    type: np.ndarray
    pressure: np.ndarray
    triangles: np.ndarray
    spacing: float
    time: float

    @property
    def fluid(self) -> np.ndarray:
        """Boolean mask of the fluid particles."""
        return self.type == 0

    @property
    def wall(self) -> np.ndarray:
        """Boolean mask of the wall particles."""
        return self.type == 1

    @property
    def n_fluid(self) -> int:
        return int(np.count_nonzero(self.fluid))

    @property
    def n_wall(self) -> int:
        return int(np.count_nonzero(self.wall))

    @property
    def centroid(self) -> np.ndarray:
        """Volume centroid of the closed wall mesh, as the shape metrics measure it
        (:func:`cellshrink.metrics.volume_centroid` of the wall vertices); the mean wall vertex if
        the volume is not positive."""
        wall = np.unique(self.triangles)
        try:
            return volume_centroid(self.points[wall], np.searchsorted(wall, self.triangles))
        except ValueError:
            return self.points[wall].mean(axis=0)

    @property
    def bond_length(self) -> float:
        """Mean edge length of the wall triangles (m)."""
        p = self.points
        t = self.triangles
        e = np.concatenate([p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 1]], p[t[:, 0]] - p[t[:, 2]]])
        return float(np.mean(np.linalg.norm(e, axis=1)))


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _mesh_volume(points: np.ndarray, triangles: np.ndarray) -> float:
    a, b, c = (points[triangles[:, k]] for k in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum()) / 6.0


def read_state(path: str | os.PathLike) -> StateDump:
    """Read the arrays of a cellshrink ``.vtu`` dump (``final.vtu`` or a snapshot).

    Raises ValueError (one line, naming the file) if the file is missing, is not a
    readable VTU, or lacks the point data ``type``/``pressure`` or the wall triangles.
    """
    path = Path(path)
    if path.suffix.lower() != ".vtu":
        raise ValueError(f"{path}: expected a .vtu file (UnstructuredGrid written by cellshrink)")
    if not path.is_file():
        raise ValueError(f"{path}: file not found")
    import meshio  # a declared dependency; imported here to keep `import cellshrink` light

    try:
        # the format's own reader: meshio.read() prints and calls sys.exit() on a ReadError
        mesh = meshio.vtu.read(str(path))
    except Exception as exc:  # meshio raises many types (ReadError, ParseError, KeyError, ...)
        raise ValueError(f"{path}: not a readable VTU file ({_first_line(exc)})") from None

    points = np.asarray(mesh.points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3 or points.shape[0] == 0:
        raise ValueError(f"{path}: expected (N, 3) points, got shape {points.shape}")
    n = points.shape[0]
    data = mesh.point_data
    for name in ("type", "pressure"):
        if name not in data:
            raise ValueError(f"{path}: no point data {name!r} (not a cellshrink particle dump?)")
    kind = np.asarray(data["type"]).reshape(-1)
    pressure = np.asarray(data["pressure"], dtype=np.float64).reshape(-1)
    if kind.shape[0] != n or pressure.shape[0] != n:
        raise ValueError(f"{path}: point data 'type'/'pressure' do not have one value per point")
    kind = kind.astype(np.int64)
    tris = [np.asarray(c.data) for c in mesh.cells if c.type == "triangle"]
    if not tris:
        raise ValueError(f"{path}: no wall triangles (VTK_TRIANGLE cells) in the file")
    triangles = np.concatenate(tris).astype(np.int64)
    if triangles.min() < 0 or triangles.max() >= n:
        raise ValueError(f"{path}: wall triangle index out of range")
    if not np.all(np.isfinite(points)):
        raise ValueError(f"{path}: points contain NaN or infinite values")

    fluid = kind == 0
    spacing = math.nan
    if "mass" in data and "density" in data:
        m = np.asarray(data["mass"], dtype=np.float64).reshape(-1)[fluid]
        rho = np.asarray(data["density"], dtype=np.float64).reshape(-1)[fluid]
        ok = (rho > 0) & (m > 0)
        if ok.any():
            spacing = float(np.median(np.cbrt(m[ok] / rho[ok])))
    if not math.isfinite(spacing) or spacing <= 0.0:
        volume = abs(_mesh_volume(points, triangles))
        spacing = (volume / max(int(fluid.sum()), 1)) ** (1.0 / 3.0)
    if not math.isfinite(spacing) or spacing <= 0.0:
        raise ValueError(f"{path}: cannot determine the fluid particle spacing")

    time = 0.0
    tv = mesh.field_data.get("TimeValue") if mesh.field_data else None
    if tv is not None and np.size(tv):
        time = float(np.asarray(tv).reshape(-1)[0])
    return StateDump(path, points, kind, pressure, triangles, spacing, time)
