"""Tests for cellshrink.physics.containment (winding-number inside tests)."""


import numpy as np
import pytest

from meshes import icosphere, voxel_mesh

from cellshrink.physics.containment import (
    count_outside,
    outside_indices,
    point_triangle_distance,
    points_inside_mesh,
    safe_radius,
    surface_offsets,
    winding_number,
)



L_VOXELS = np.zeros((2, 2, 1), bool)
L_VOXELS[0, 0, 0] = L_VOXELS[1, 0, 0] = L_VOXELS[0, 1, 0] = True


def test_sphere_grid():
    v, f = icosphere(3, 1.0)
    g = np.linspace(-1.4, 1.4, 15)
    pts = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    r = np.linalg.norm(pts, axis=1)
    pts = pts[np.abs(r - 1.0) > 0.02]  # mesh is inscribed: skip the thin ambiguous band
    inside = points_inside_mesh(pts, v, f)
    assert inside.dtype == np.bool_ and inside.shape == (len(pts),)
    np.testing.assert_array_equal(inside, np.linalg.norm(pts, axis=1) < 1.0)
    assert winding_number(np.zeros(3), v, f) == pytest.approx(1.0, abs=1e-12)
    assert winding_number(np.array([3.0, 0.1, 0.2]), v, f) == pytest.approx(0.0, abs=1e-12)
    assert winding_number(np.zeros(3), v, f[:, ::-1]) == pytest.approx(-1.0, abs=1e-12)


def test_l_shape_grid():
    v, f = voxel_mesh(L_VOXELS)
    g = np.arange(-0.375, 2.5, 0.25)  # never on a face (faces at integers)
    gz = np.arange(-0.375, 1.5, 0.25)
    pts = np.stack(np.meshgrid(g, g, gz, indexing="ij"), axis=-1).reshape(-1, 3)
    idx = np.floor(pts).astype(int)
    ok = np.all((idx >= 0) & (idx < L_VOXELS.shape), axis=1)
    expected = np.zeros(len(pts), bool)
    expected[ok] = L_VOXELS[tuple(idx[ok].T)]
    assert expected.any() and (~expected).any()
    np.testing.assert_array_equal(points_inside_mesh(pts, v, f), expected)
    # the notch corner (1.5, 1.5, .5) is inside the bounding box but outside the L
    assert not points_inside_mesh(np.array([[1.5, 1.5, 0.5]]), v, f)[0]


def test_point_triangle_distance():
    rng = np.random.default_rng(7)
    u, w = np.meshgrid(np.linspace(0, 1, 301), np.linspace(0, 1, 301))
    m = u + w <= 1.0
    u, w = u[m], w[m]
    for _ in range(30):
        a, b, c = rng.normal(size=(3, 3))
        p = rng.normal(size=3) * 2
        samples = a + u[:, None] * (b - a) + w[:, None] * (c - a)
        brute = np.min(np.linalg.norm(samples - p, axis=1))
        d = point_triangle_distance(p, a, b, c)
        assert d <= brute + 1e-12
        assert brute - d < 2e-2 * max(1.0, np.linalg.norm(b - a) + np.linalg.norm(c - a))
    a, b, c = np.eye(3)
    assert point_triangle_distance(np.zeros(3), a, b, c) == pytest.approx(1 / np.sqrt(3))
    assert point_triangle_distance(np.array([2.0, 0, 0]), a, b, c) == pytest.approx(1.0)
    assert point_triangle_distance(np.array([1.0, 1.0, -1.0]), a, b, c) == pytest.approx(
        np.linalg.norm([1.0, 1.0, -1.0] - np.array([0.5, 0.5, 0.0]))
    )


def test_surface_offsets_against_a_sampled_surface():
    """Each point minus its closest point on the mesh: its length is the smallest point-triangle
    distance (against the brute force over the triangles), and the closest point lies on the surface
    (no point of a fine sampling of the triangles is closer)."""
    v, f = voxel_mesh(L_VOXELS)
    rng = np.random.default_rng(7)
    pts = rng.uniform(-0.5, 2.5, size=(200, 3)) * np.array([1.0, 1.0, 0.5])
    off = surface_offsets(pts, v, f)
    d = np.linalg.norm(off, axis=1)
    brute = np.array([min(point_triangle_distance(q, v[a], v[b], v[c]) for a, b, c in f) for q in pts])
    np.testing.assert_allclose(d, brute, rtol=1e-12, atol=1e-14)
    u, w = np.meshgrid(np.linspace(0, 1, 41), np.linspace(0, 1, 41))
    keep = (u + w) <= 1.0
    u, w = u[keep], w[keep]
    samples = np.concatenate([v[a] + np.outer(u, v[b] - v[a]) + np.outer(w, v[c] - v[a]) for a, b, c in f])
    nearest = np.array([np.linalg.norm(samples - q, axis=1).min() for q in pts])
    assert np.all(d <= nearest + 1e-12)
    closest = pts - off
    on_surface = np.array([min(point_triangle_distance(c, v[a], v[b], v[cc]) for a, b, cc in f) for c in closest])
    assert on_surface.max() < 1e-12


def test_safe_radius():
    v, f = icosphere(3, 2.0)
    r = safe_radius(v, f, np.zeros(3))
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    n /= np.linalg.norm(n, axis=1)[:, None]
    plane_dist = np.min(np.einsum("ij,ij->i", n, v[f[:, 0]]))  # origin projects inside faces
    assert r == pytest.approx(plane_dist, rel=1e-12)
    assert safe_radius(v, f, np.array([5.0, 0, 0])) == -1.0


@pytest.mark.parametrize("case", ["ellipsoid", "l_shape", "l_shape_bad_centroid", "far_centroid"])
def test_count_outside_matches_brute_force(case):
    rng = np.random.default_rng(3)
    if case == "ellipsoid":
        v, f = icosphere(3, 1.0)
        v = v * [1.3, 1.0, 0.7] * (1 + 0.05 * np.sin(5 * v[:, :1]))
        centroid = np.zeros(3)
        pts = rng.uniform(-1.5, 1.5, size=(3000, 3))
    else:
        v, f = voxel_mesh(L_VOXELS)
        pts = rng.uniform(-0.3, 2.3, size=(3000, 3))
        centroid = {"l_shape": np.array([5 / 6, 5 / 6, 0.5]),
                    "l_shape_bad_centroid": np.array([1.5, 1.5, 0.5]),  # in the notch
                    "far_centroid": np.array([10.0, -3.0, 2.0])}[case]
    brute = ~points_inside_mesh(pts, v, f)
    idx = outside_indices(pts, v, f, centroid)
    assert idx.dtype == np.int64
    np.testing.assert_array_equal(idx, np.nonzero(brute)[0])
    n = count_outside(pts, v, f, centroid)
    assert isinstance(n, int) and n == int(brute.sum())
    assert 0 < n < len(pts)


def _shell(rng, n, r0, r1):
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    r = (r0**3 + rng.random(n) * (r1**3 - r0**3)) ** (1 / 3)
    return d * r[:, None]


def test_outside_count_on_a_leaked_cloud():
    """6000 points (1500 in the outer 7 um) vs a 5120-triangle sphere: the fast count equals the
    exact winding test, with and without 1 % of the shell pushed out (its timing is in
    scripts/benchmark.py --kernels)."""
    rng = np.random.default_rng(0)
    radius = 75e-6
    v, f = icosphere(4, radius)
    pts = np.vstack([_shell(rng, 4500, 0.0, 68e-6), _shell(rng, 1500, 68e-6, radius)])
    leaked = pts.copy()
    leaked[-60:] *= 1.01 * radius / np.linalg.norm(leaked[-60:], axis=1)[:, None]  # 1 % leaked
    c = np.zeros(3)
    brute = ~points_inside_mesh(leaked, v, f)
    assert count_outside(leaked, v, f, c) == int(brute.sum()) >= 60
    assert count_outside(pts, v, f, c) == int((~points_inside_mesh(pts, v, f)).sum())
