"""Tests of the matplotlib pictures of a cell state (cellshrink.render).

Synthetic dumps (an icosphere wall around a cubic lattice of fluid particles, written by
cellshrink.io.vtk.write_vtu) keep these fast; one check on a real smoke run is marked
``physics`` (run it with ``-m physics``).
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from matplotlib.colors import TwoSlopeNorm
from matplotlib.image import imread

from cellshrink.geometry import icosphere
from cellshrink.io.run_folder import FINAL_VTU, RunFolder, RunFolderError, state_label
from cellshrink.io.vtk import ParticleFrame, write_vtu
from cellshrink.render import (
    make_montage_figure,
    make_section,
    make_state_figure,
    read_state,
    render_montage,
    render_state,
)

ROOT = Path(__file__).resolve().parents[1]
RADIUS = 50e-6
SPACING = 8e-6
WALL_GREEN = np.array([0x2C, 0xA0, 0x2C]) / 255.0  # render._WALL_PARTICLE_COLOUR


def synthetic_frame(radius=RADIUS, spacing=SPACING, subdivisions=3, squash=(1.0, 1.0, 1.0),
                    centre=(0.0, 0.0, 0.0), negative=False, time=1.25e-5):
    """A wall icosphere of ``radius`` (scaled by ``squash``) around lattice fluid particles."""
    v, tri = icosphere(subdivisions)
    wall = v * radius * np.asarray(squash)
    g = np.arange(-radius, radius + 0.5 * spacing, spacing) + 0.5 * spacing
    gx, gy, gz = np.meshgrid(g, g, g, indexing="ij")
    lat = np.stack([gx.ravel(), gy.ravel(), gz.ravel()], axis=1)
    lat = lat[np.linalg.norm(lat / np.asarray(squash), axis=1) < radius - 0.6 * spacing]
    nf, nw = len(lat), len(wall)
    points = np.concatenate([lat, wall]) + np.asarray(centre)
    r = np.linalg.norm(lat, axis=1) / radius
    p_fluid = 150e3 + 40e3 * r**2  # Pa, higher near the wall
    if negative:
        p_fluid[np.argmax(r)] = -8e3
    data = {
        "type": np.concatenate([np.zeros(nf, np.int32), np.ones(nw, np.int32)]),
        "id": np.arange(nf + nw, dtype=np.int64),
        "mass": np.concatenate([np.full(nf, 1000.0 * spacing**3), np.full(nw, 1e-13)]),
        "density": np.concatenate([np.full(nf, 1000.0), np.zeros(nw)]),
        "pressure": np.concatenate([p_fluid, np.zeros(nw)]),
        "velocity": np.zeros((nf + nw, 3)),
        "speed": np.zeros(nf + nw),
    }
    return ParticleFrame(points, data, tri + nf, time)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A fake run folder with two states: fresh, and shrunk to half the volume (one negative pressure)."""
    root = tmp_path_factory.mktemp("run")
    (root / "config.resolved.toml").write_text('food = "apple"\n[sweep]\nstates = [1.0, 0.5, 0.2]\n')
    s = 0.5 ** (1.0 / 3.0)
    write_vtu(_mk(root / "states" / "00_x1.00") / "final.vtu", synthetic_frame())
    write_vtu(_mk(root / "states" / "01_x0.50") / "final.vtu",
              synthetic_frame(radius=RADIUS * s, spacing=SPACING * s, negative=True))
    return root


def _mk(d: Path) -> Path:
    d.mkdir(parents=True)
    return d


def finished(run_dir: Path) -> list[tuple[str, Path]]:
    """``(label, final.vtu)`` of the states of a run folder that have one."""
    return [(s.label, s.folder.final_vtu) for s in RunFolder(run_dir).select(None, FINAL_VTU)]


def _one_line_value_error(excinfo) -> str:
    msg = str(excinfo.value)
    assert msg and "\n" not in msg
    return msg


# ----------------------------------------------------------------------------- reading


def test_read_state(run_dir):
    path = run_dir / "states" / "00_x1.00" / "final.vtu"
    frame = synthetic_frame()
    st = read_state(path)
    nf = int(np.count_nonzero(frame.point_data["type"] == 0))
    assert st.n_fluid == nf and st.n_wall == 642
    assert np.array_equal(st.points, frame.points)
    assert np.array_equal(st.pressure, frame.point_data["pressure"])
    assert np.array_equal(st.triangles, frame.triangles) and st.triangles.min() == nf
    assert st.spacing == pytest.approx(SPACING, rel=1e-12)
    assert st.time == 1.25e-5
    assert np.allclose(st.centroid, 0.0, atol=1e-3 * RADIUS)
    # mean icosphere(3) edge on a 50 µm sphere: about 7.4 µm
    assert 6e-6 < st.bond_length < 9e-6


def test_spacing_fallback_without_mass(tmp_path):
    frame = synthetic_frame()
    data = {k: v for k, v in frame.point_data.items() if k not in ("mass", "density")}
    write_vtu(tmp_path / "f.vtu", ParticleFrame(frame.points, data, frame.triangles, 0.0))
    st = read_state(tmp_path / "f.vtu")
    volume = 4.0 / 3.0 * math.pi * RADIUS**3  # the icosphere(3) volume is ~1 % less
    assert st.spacing == pytest.approx((volume / st.n_fluid) ** (1 / 3), rel=0.01)


def test_run_folder_states_and_labels(run_dir, tmp_path):
    """The run folder answers which states have a final.vtu (the one 0.2 lacks is left out)."""
    states = finished(run_dir)
    assert [lab for lab, _ in states] == ["X/X0 = 1.00", "X/X0 = 0.50"]
    assert [p.parent.name for _, p in states] == ["00_x1.00", "01_x0.50"]
    assert state_label("10_x0.05") == "X/X0 = 0.05" and state_label("other") == "other"
    folder = RunFolder(run_dir)
    assert folder.state_for(0.5).folder.final_vtu == run_dir / "states" / "01_x0.50" / "final.vtu"
    with pytest.raises(RunFolderError) as e:
        folder.select([0.2], FINAL_VTU)
    assert "01_x0.50" not in str(e.value) and "02_x0.20 has no final.vtu" in _one_line_value_error(e)
    with pytest.raises(RunFolderError) as e:
        folder.state_for(0.3)
    assert "0.3 is not in the sweep; allowed: 1, 0.5, 0.2" in _one_line_value_error(e)
    with pytest.raises(ValueError) as e:
        finished(tmp_path)
    assert "no config.resolved.toml" in _one_line_value_error(e)
    (tmp_path / "config.resolved.toml").write_text("[sweep]\nstates = [1.0]\n")
    (tmp_path / "states" / "00_x1.00").mkdir(parents=True)
    with pytest.raises(ValueError) as e:
        finished(tmp_path)
    assert "no state has a final.vtu" in _one_line_value_error(e)


# ----------------------------------------------------------------------------- section geometry


def test_section_slab_has_both_kinds_and_closed_outline(run_dir):
    st = read_state(run_dir / "states" / "00_x1.00" / "final.vtu")
    sec = make_section(st, "z")
    assert np.allclose(sec.normal, [0, 0, 1])
    assert sec.thickness == pytest.approx(SPACING)
    # the slab holds the lattice layer at z = +-4 µm (both within +-spacing/2) and a wall ring
    assert np.all(np.abs(sec.distance[sec.in_slab]) <= 0.5 * SPACING)
    nf_slab = int(np.count_nonzero(sec.in_slab & st.fluid))
    nw_slab = int(np.count_nonzero(sec.in_slab & st.wall))
    assert nf_slab > 50 and nw_slab > 10
    # lab coordinates in the plane
    assert np.allclose(sec.coords, st.points[:, :2])

    # every segment starts on the edge another one ends on: a permutation -> closed loops
    assert len(np.unique(sec.start_edge)) == len(sec.segments)
    assert np.array_equal(np.sort(sec.start_edge), np.sort(sec.end_edge))
    assert sec.closed and len(sec.loops) == 1
    loop = sec.loops[0]
    nxt = np.roll(loop, -1, axis=0)
    perimeter = float(np.sum(np.linalg.norm(nxt - loop, axis=1)))
    assert perimeter == pytest.approx(2 * math.pi * RADIUS, rel=0.01)
    r = np.linalg.norm(loop, axis=1)
    assert r.max() <= RADIUS * (1 + 1e-12) and r.min() > 0.98 * RADIUS
    # counter-clockwise about +z (outward mesh): positive signed area ~ pi R^2
    area = 0.5 * float(np.sum(loop[:, 0] * nxt[:, 1] - nxt[:, 0] * loop[:, 1]))
    assert area == pytest.approx(math.pi * RADIUS**2, rel=0.02)


def test_section_axes_and_offset_centre(tmp_path):
    centre = np.array([5e-6, -3e-6, 7e-6])
    write_vtu(tmp_path / "e.vtu", synthetic_frame(squash=(1.0, 0.8, 0.5), centre=centre))
    st = read_state(tmp_path / "e.vtu")
    assert np.allclose(st.centroid, centre, atol=1e-3 * RADIUS)
    thin = make_section(st, "thin")
    assert abs(thin.normal[2]) == pytest.approx(1.0, abs=1e-6)  # the squashed axis
    assert abs(thin.u[0]) == pytest.approx(1.0, abs=1e-6)  # the longest axis
    assert np.allclose(np.cross(thin.u, thin.w), thin.normal)
    assert thin.closed and len(thin.loops) == 1
    ext = np.ptp(thin.loops[0], axis=0)
    assert ext == pytest.approx([2 * RADIUS, 1.6 * RADIUS], rel=0.01)
    sx = make_section(st, "x", thickness=4e-6)
    assert sx.labels == ("y", "z") and sx.thickness == 4e-6 and sx.closed
    assert np.ptp(sx.loops[0], axis=0) == pytest.approx([1.6 * RADIUS, 1.0 * RADIUS], rel=0.01)
    assert np.mean(sx.loops[0], axis=0) == pytest.approx(centre[1:], abs=0.01 * RADIUS)
    with pytest.raises(ValueError) as e:
        make_section(st, "w")
    assert "section axis must be one of" in _one_line_value_error(e)


# ----------------------------------------------------------------------------- pictures


def _rgb(path: Path) -> np.ndarray:
    img = imread(path)
    assert img.ndim == 3 and img.shape[2] in (3, 4)
    return img[:, :, :3]


def _green_pixels(rgb: np.ndarray) -> int:
    return int(np.count_nonzero(np.all(np.abs(rgb - WALL_GREEN) < 0.03, axis=2)))


@pytest.mark.parametrize("state", ["00_x1.00", "01_x0.50"])
def test_render_state_png(run_dir, tmp_path, state):
    out = tmp_path / "sub" / f"{state}.png"
    assert render_state(run_dir / "states" / state / "final.vtu", out) == out
    rgb = _rgb(out)
    assert rgb.shape[:2] == (810, 1650)  # 11 x 5.4 in at 150 dpi
    left, right = rgb[:, :780], rgb[:, 830:]
    assert left.std() > 0.05 and right.std() > 0.05  # neither panel blank
    # 3-D panel: shaded green faces over a range of brightness (the light is visible)
    g = left[(left[:, :, 1] > left[:, :, 0] + 0.05) & (left[:, :, 1] > left[:, :, 2] + 0.05)]
    assert len(g) > 20000 and np.ptp(g[:, 1]) > 0.3
    # section panel: wall particles (green) and pressure-coloured fluid
    assert _green_pixels(right) > 500 and _green_pixels(left) == 0
    assert not list(out.parent.glob(".*"))  # atomic write left no temp file


def test_state_figure_colour_scales(run_dir):
    fresh = read_state(run_dir / "states" / "00_x1.00" / "final.vtu")
    dry = read_state(run_dir / "states" / "01_x0.50" / "final.vtu")
    fig = make_state_figure(fresh)
    coll = fig.axes[1].collections[0]
    assert coll.get_cmap().name == "plasma" and not isinstance(coll.norm, TwoSlopeNorm)
    assert 150.0 <= coll.norm.vmin < coll.norm.vmax <= 190.0  # kPa
    fig = make_state_figure(dry)
    coll = fig.axes[1].collections[0]
    assert isinstance(coll.norm, TwoSlopeNorm) and coll.norm.vcenter == 0.0
    assert coll.norm.vmin == pytest.approx(-8.0) and coll.get_cmap().name == "RdBu_r"
    fig = make_state_figure(fresh, pressure_range_kpa=(0, 300), title="custom")
    assert (fig.axes[1].collections[0].norm.vmin, fig.axes[1].collections[0].norm.vmax) == (0, 300)
    assert "custom" in [t.get_text() for t in fig.texts]


def test_render_state_pdf(run_dir, tmp_path):
    out = tmp_path / "s.pdf"
    render_state(run_dir / "states" / "00_x1.00" / "final.vtu", out, axis="thin", view=(10, 30))
    assert out.read_bytes().startswith(b"%PDF-")


def test_render_montage_common_scale(run_dir, tmp_path):
    out = tmp_path / "montage.png"
    render_montage(finished(run_dir), out)
    rgb = _rgb(out)
    # 2 columns: 2 * 3.3 + 1.0 in wide; one row 6.34 + 0.45 in high; 150 dpi
    assert rgb.shape[1] == 1140 and rgb.shape[0] == 1018
    assert rgb.std() > 0.05 and _green_pixels(rgb) > 500

    states = [(lab, read_state(p)) for lab, p in finished(run_dir)]
    fig = make_montage_figure(states, columns=1, title="apple")
    ax3 = [ax for ax in fig.axes if ax.name == "3d"]
    ax2 = [ax for ax in fig.axes if ax.name != "3d" and ax.get_xlabel() == "x (µm)"]
    assert len(ax3) == 2 and len(ax2) == 2
    for get in ("get_xlim", "get_ylim", "get_zlim"):
        assert getattr(ax3[0], get)() == getattr(ax3[1], get)()
    assert ax2[0].get_xlim() == ax2[1].get_xlim() and ax2[0].get_ylim() == ax2[1].get_ylim()
    assert ax2[0].collections[0].norm is ax2[1].collections[0].norm  # one colour scale
    lo, hi = ax2[0].get_xlim()
    assert hi - lo > 2 * RADIUS  # the fresh cell fits
    texts = [t.get_text() for t in fig.texts]
    assert "X/X0 = 1.00" in texts and "X/X0 = 0.50" in texts and "apple" in texts


# ----------------------------------------------------------------------------- errors


def test_errors_are_one_line_value_errors(run_dir, tmp_path):
    good = run_dir / "states" / "00_x1.00" / "final.vtu"
    cases = [
        (lambda: render_state(good, tmp_path / "x.jpg"), "unsupported output suffix '.jpg'"),
        (lambda: render_montage(finished(run_dir), tmp_path / "x"), "unsupported output suffix ''"),
        (lambda: render_state(tmp_path / "missing.vtu", tmp_path / "x.png"), "file not found"),
        (lambda: render_state(run_dir / "states" / "00_x1.00" / "final.vtp", tmp_path / "x.png"),
         "expected a .vtu file"),
        (lambda: render_montage([], tmp_path / "x.png"), "no states given"),
        (lambda: render_montage([good], tmp_path / "x.png"), "must be a (label, vtu_path) pair"),
        (lambda: render_montage([("a", good)], tmp_path / "x.png", columns=0), "columns must be a positive int"),
        (lambda: render_state(good, tmp_path / "x.png", view=(1,)), "view must be"),
        (lambda: render_state(good, tmp_path / "x.png", pressure_range_kpa=(5, 1)), "low < high"),
    ]
    garbage = tmp_path / "garbage.vtu"
    garbage.write_bytes(b"\x00\x01 not xml at all")
    cases.append((lambda: read_state(garbage), "not a readable VTU file"))
    frame = synthetic_frame()
    write_vtu(tmp_path / "notri.vtu", ParticleFrame(frame.points, frame.point_data, None, 0.0))
    cases.append((lambda: read_state(tmp_path / "notri.vtu"), "no wall triangles"))
    nop = {k: v for k, v in frame.point_data.items() if k != "pressure"}
    write_vtu(tmp_path / "nop.vtu", ParticleFrame(frame.points, nop, frame.triangles, 0.0))
    cases.append((lambda: read_state(tmp_path / "nop.vtu"), "no point data 'pressure'"))
    blocker = tmp_path / "file"
    blocker.write_text("")
    cases.append((lambda: render_state(good, blocker / "x.png"), "cannot write"))

    for call, expected in cases:
        with pytest.raises(ValueError) as e:
            call()
        assert expected in _one_line_value_error(e), (expected, str(e.value))
    assert not list(tmp_path.glob("x.*"))


# ----------------------------------------------------------------------------- a real run


@pytest.mark.physics
def test_render_real_smoke_run(tmp_path):
    """The smoke sweep's dumps (meshio reads our raw appended UInt64-header VTU) render."""
    out = tmp_path / "run"
    proc = subprocess.run(
        [sys.executable, "-m", "cellshrink.cli", "run", str(ROOT / "configs" / "smoke.toml"),
         "--out", str(out), "--jobs", "1"],
        capture_output=True, text=True, timeout=600, env={**__import__("os").environ, "NUMBA_NUM_THREADS": "1"},
    )
    assert proc.returncode == 0, proc.stderr
    states = finished(out)
    assert [lab for lab, _ in states] == ["X/X0 = 1.00", "X/X0 = 0.50"]
    for lab, path in states:
        st = read_state(path)
        assert st.n_wall == 162 and len(st.triangles) == 320
        sec = make_section(st)
        assert sec.closed and np.any(sec.in_slab & st.fluid) and np.any(sec.in_slab & st.wall)
        png = tmp_path / f"{path.parent.name}.png"
        render_state(path, png)
        assert _rgb(png).shape[:2] == (810, 1650) and _rgb(png).std() > 0.05
    render_montage(states, tmp_path / "m.png")
    assert _rgb(tmp_path / "m.png").std() > 0.05


def dimpled_frame(d=0.3, axis=(0.6, 0.0, 0.8)):
    """The synthetic cell with its wall's cap of height d·R about ``axis`` reflected through its base
    plane (a mirror-buckled wall) and the fluid particles outside the dimpled wall dropped."""
    frame = synthetic_frame(subdivisions=4)
    nf = int(np.count_nonzero(frame.point_data["type"] == 0))
    a = np.asarray(axis) / np.linalg.norm(axis)
    p = frame.points.copy()
    z = p @ a
    cap = z > (1.0 - d) * RADIUS
    cap[:nf] = False
    p[cap] += (2.0 * ((1.0 - d) * RADIUS - z[cap]))[:, None] * a
    keep = np.concatenate([z[:nf] < (1.0 - 2.0 * d) * RADIUS - SPACING, np.ones(len(p) - nf, bool)])
    index = np.cumsum(keep) - 1
    data = {k: v[keep] for k, v in frame.point_data.items()}
    return ParticleFrame(p[keep], data, index[frame.triangles], frame.time), a


def test_dimple_section_runs_through_the_dimple_axis(tmp_path):
    frame, a = dimpled_frame()
    write_vtu(tmp_path / "final.vtu", frame)
    st = read_state(tmp_path / "final.vtu")
    sec = make_section(st, "dimple")
    assert np.allclose(sec.w, a, atol=0.01) and abs(sec.normal @ a) < 0.01  # the axis lies in the plane, up
    assert np.allclose(sec.origin, 0.0, atol=1e-3 * RADIUS)  # through the outer sphere's centre
    # the cut's lowest point along the axis is the inverted apex, 2d = 0.6 R below the sphere's pole
    heights = np.concatenate([lp[:, 1] for lp in sec.loops])
    assert heights.max() == pytest.approx((1.0 - 0.3) * RADIUS, rel=0.02)  # the rim
    assert sec.loops and sec.closed
    fig = make_state_figure(st, axis="dimple")
    ax3 = fig.axes[0]
    assert ax3.elev == pytest.approx(math.degrees(math.asin(a[2])), abs=1.0)
    assert ax3.azim == pytest.approx(math.degrees(math.atan2(a[1], a[0])), abs=1.0)
    # a sphere has no dimple: the plane z, said so
    write_vtu(tmp_path / "sphere.vtu", synthetic_frame())
    assert make_section(read_state(tmp_path / "sphere.vtu"), "dimple").description.startswith("no dimple")
