"""Tests for cellshrink.geometry."""

import math

import numpy as np
import pytest

from cellshrink.geometry import (
    bond_incidence,
    bond_rest_areas,
    fluid_shell_lattice,
    icosphere,
    icosphere_along_curve,
    icosphere_bond_length_stats,
    mesh_edges,
    spatial_order,
    triangle_areas,
)


def nearest_neighbour_distances(p: np.ndarray) -> np.ndarray:
    """Brute-force NN distance of every point (chunked)."""
    sq = np.einsum("ij,ij->i", p, p)
    out = np.empty(len(p))
    for s in range(0, len(p), 1024):
        blk = p[s:s + 1024]
        d2 = sq[s:s + 1024, None] + sq[None, :] - 2.0 * blk @ p.T
        d2[np.arange(len(blk)), np.arange(s, s + len(blk))] = np.inf
        out[s:s + 1024] = np.sqrt(np.maximum(d2.min(axis=1), 0.0))
    return out


# ---------------------------------------------------------------- icosphere
@pytest.mark.parametrize("n", range(5))
def test_icosphere_counts_and_topology(n):
    v, f = icosphere(n)
    e = mesh_edges(f)
    assert v.dtype == np.float64 and f.dtype == np.int64 and e.dtype == np.int64
    assert v.shape == (10 * 4**n + 2, 3)
    assert f.shape == (20 * 4**n, 3)
    assert e.shape == (30 * 4**n, 2)
    assert len(v) - len(e) + len(f) == 2
    # every vertex used, no degenerate triangles
    assert np.array_equal(np.unique(f), np.arange(len(v)))
    assert np.all((f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2]))
    # each edge in exactly two triangles, and with opposite directions (manifold, consistent)
    directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    assert len(np.unique(directed, axis=0)) == len(directed)
    und, counts = np.unique(np.sort(directed, axis=1), axis=0, return_counts=True)
    assert np.array_equal(und, e)
    assert np.all(counts == 2)
    # unit sphere and outward orientation
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1.0, rtol=0, atol=1e-12)
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    assert np.all(np.einsum("ij,ij->i", np.cross(b - a, c - a), a + b + c) > 0)


def test_icosphere_deterministic_and_volume():
    v1, f1 = icosphere(4)
    v2, f2 = icosphere(4)
    assert np.array_equal(v1, v2) and np.array_equal(f1, f2)
    a, b, c = v1[f1[:, 0]], v1[f1[:, 1]], v1[f1[:, 2]]
    vol = np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0
    ball = 4.0 * math.pi / 3.0
    assert vol < ball
    assert vol > 0.995 * ball
    # inscribed polyhedron area also slightly below 4*pi
    area = triangle_areas(v1, f1).sum()
    assert 0.99 * 4 * math.pi < area < 4 * math.pi


def test_icosphere_level0_is_regular():
    v, f = icosphere(0)
    e = mesh_edges(f)
    length = np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1)
    # regular icosahedron inscribed in unit sphere: edge = 4 / sqrt(10 + 2 sqrt 5)
    np.testing.assert_allclose(length, 4.0 / math.sqrt(10 + 2 * math.sqrt(5)), rtol=1e-12)


def test_icosphere_level6_counts():
    v, f = icosphere(6)
    assert len(v) == 40962 and len(f) == 81920


@pytest.mark.parametrize("bad", [-1, 8, 2.0, "3", None, True])
def test_icosphere_bad_subdivisions(bad):
    with pytest.raises(ValueError, match="subdivisions"):
        icosphere(bad)


def test_icosphere_accepts_numpy_int():
    v, _ = icosphere(np.int64(1))
    assert len(v) == 42


# ------------------------------------------------------------------ edges
def test_renumber_vertices_keeps_the_mesh():
    from cellshrink.geometry import renumber_vertices

    v, f = icosphere(2)
    order = np.random.default_rng(3).permutation(v.shape[0])
    v2, f2 = renumber_vertices(v, f, order)
    np.testing.assert_array_equal(v2, v[order])
    np.testing.assert_array_equal(v2[f2], v[f])  # every triangle the same corners, same orientation
    with pytest.raises(ValueError, match="permutation"):
        renumber_vertices(v, f, np.zeros(v.shape[0], np.int64))


def test_wall_numbering_follows_the_curve():
    v, f = icosphere(4)
    unit, tris, ico = icosphere_along_curve(4)
    np.testing.assert_array_equal(unit, v[ico])
    np.testing.assert_array_equal(unit[tris], v[f])
    # the curve takes the lower hemisphere (z ≤ 0, the equator's 64 particles included) first, and
    # the first quarter lies in one quadrant of it
    n = unit.shape[0]
    lower = np.count_nonzero(v[:, 2] <= 0.0)
    assert n // 2 < lower < 0.54 * n
    assert np.all(unit[:lower, 2] <= 0.0) and np.all(unit[lower:, 2] > 0.0)
    assert np.all(unit[: n // 4, 1] <= 0.0)
    # consecutive particles are neighbours on the sphere: the mean step is 1.58 mean bonds (4.15
    # in the icosphere's own numbering, whose subdivision levels are spread over the whole sphere)
    e = mesh_edges(f)
    bond = np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1).mean()
    assert np.linalg.norm(np.diff(unit, axis=0), axis=1).mean() < 1.7 * bond
    assert np.linalg.norm(np.diff(v, axis=0), axis=1).mean() > 4.0 * bond


def test_mesh_edges_sorted_unique():
    e = mesh_edges(np.array([[0, 1, 2], [2, 1, 3]]))
    assert np.array_equal(e, [[0, 1], [0, 2], [1, 2], [1, 3], [2, 3]])
    _, f = icosphere(3)
    e = mesh_edges(f)
    assert np.all(e[:, 0] < e[:, 1])
    keys = e[:, 0] * 10**6 + e[:, 1]
    assert np.all(np.diff(keys) > 0)


def test_triangle_areas_known():
    v = np.array([[0.0, 0, 0], [2, 0, 0], [0, 3, 0], [0, 0, 1]])
    f = np.array([[0, 1, 2], [0, 1, 3]])
    np.testing.assert_allclose(triangle_areas(v, f), [3.0, 1.0], rtol=1e-14)


# ------------------------------------------------------------- rest areas
@pytest.mark.parametrize("n", [0, 1, 3, 5])
def test_bond_rest_areas_sum_to_total(n):
    v, f = icosphere(n)
    e = mesh_edges(f)
    ab = bond_rest_areas(v, f, e)
    assert ab.shape == (len(e),)
    total = triangle_areas(v, f).sum()
    assert abs(ab.sum() - total) <= 1e-12 * total
    assert np.all(ab > 0)


def test_bond_rest_areas_level0_equal_and_value():
    v, f = icosphere(0)
    e = mesh_edges(f)
    ab = bond_rest_areas(v, f, e)
    tri = triangle_areas(v, f)[0]
    np.testing.assert_allclose(ab, 2.0 * tri / 3.0, rtol=1e-12)


def test_bond_rest_areas_hand_example():
    # two right triangles sharing the diagonal of a unit square
    v = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
    f = np.array([[0, 1, 2], [0, 2, 3]])
    e = mesh_edges(f)  # (0,1) (0,2) (0,3) (1,2) (2,3)
    ab = bond_rest_areas(v, f, e)
    np.testing.assert_allclose(ab, [1 / 6, 1 / 3, 1 / 6, 1 / 6, 1 / 6], rtol=1e-14)


def test_bond_rest_areas_missing_edge():
    v, f = icosphere(0)
    e = mesh_edges(f)[1:]
    with pytest.raises(ValueError):
        bond_rest_areas(v, f, e)


# -------------------------------------------------------------- incidence
@pytest.mark.parametrize("n", [0, 2, 4])
def test_bond_incidence_consistent(n):
    v, f = icosphere(n)
    e = mesh_edges(f)
    start, bond, other = bond_incidence(len(v), e)
    assert start.dtype == bond.dtype == other.dtype == np.int64
    assert start.shape == (len(v) + 1,) and bond.shape == other.shape == (2 * len(e),)
    assert start[0] == 0 and start[-1] == 2 * len(e)
    deg = np.diff(start)
    assert np.all(deg[:12] == 5)
    assert np.all(deg[12:] == 6)
    owner = np.repeat(np.arange(len(v)), deg)
    for i in range(len(v)):
        assert np.all(np.diff(bond[start[i]:start[i + 1]]) > 0)
    pair = e[bond]
    # the owner is one end of its bond and `other` is the opposite end
    assert np.all((pair[:, 0] == owner) | (pair[:, 1] == owner))
    assert np.array_equal(np.where(pair[:, 0] == owner, pair[:, 1], pair[:, 0]), other)
    # every bond appears exactly twice
    assert np.array_equal(np.bincount(bond, minlength=len(e)), np.full(len(e), 2))


def test_bond_incidence_isolated_vertex():
    start, bond, other = bond_incidence(4, np.array([[0, 2], [2, 3]]))
    assert np.array_equal(start, [0, 1, 1, 3, 4])
    assert np.array_equal(bond, [0, 0, 1, 1])
    assert np.array_equal(other, [2, 0, 3, 2])


# ------------------------------------------------------- bond length stats
def test_bond_length_stats():
    lo, hi, mean = icosphere_bond_length_stats(3)
    v, f = icosphere(3)
    e = mesh_edges(f)
    length = np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1)
    assert (lo, hi, mean) == pytest.approx((length.min(), length.max(), length.mean()), rel=1e-14)
    assert lo < mean < hi
    # each level halves the length roughly
    assert icosphere_bond_length_stats(4)[2] == pytest.approx(mean / 2, rel=0.02)
    assert icosphere_bond_length_stats(3) is icosphere_bond_length_stats(3)  # cached


# ---------------------------------------------------------- fluid lattice
@pytest.mark.parametrize(
    "outer_radius, spacing",
    [(10.7, 1.0), (5.0, 1.0), (69.8e-6, 6.5e-6), (2.6, 1.0), (1.7, 1.0)],
)
def test_fluid_lattice_properties(outer_radius, spacing):
    p = fluid_shell_lattice(outer_radius, spacing, seed=0)
    assert p.dtype == np.float64 and p.ndim == 2 and p.shape[1] == 3
    ball = 4.0 * math.pi / 3.0 * (outer_radius + spacing / 2) ** 3
    tol = 0.01 if outer_radius / spacing >= 4 else 0.03  # rounding dominates tiny balls
    assert len(p) * spacing**3 == pytest.approx(ball, rel=tol)
    r = np.linalg.norm(p, axis=1)
    assert r.max() <= outer_radius * (1 + 1e-12)
    assert abs(r.max() - outer_radius) < 1e-9 * outer_radius  # outer shell on the surface
    nn = nearest_neighbour_distances(p) / spacing
    assert nn.min() >= 0.55
    assert 0.85 <= np.median(nn) <= 1.15


def test_fluid_lattice_shell_counts():
    R, d = 10.7, 1.0
    p = fluid_shell_lattice(R, d)
    r = np.linalg.norm(p, axis=1)
    on_outer = np.isclose(r, R, rtol=0, atol=1e-9)
    expected = round(4 * math.pi / 3 * ((R + d / 2) ** 3 - (R - d / 2) ** 3))
    assert on_outer.sum() == expected
    # shells are evenly spread: centroid near the origin
    assert np.linalg.norm(p[on_outer].mean(axis=0)) < 0.02 * R
    # radii sit on R - k d, plus the core
    k = (R - r) / d
    core = r < R - math.floor(R / d - 1) * d - 0.5 * d
    assert np.allclose(k[~core], np.round(k[~core]), atol=1e-9)


def test_fluid_lattice_seeds():
    a0 = fluid_shell_lattice(5.0, 1.0, seed=0)
    a0b = fluid_shell_lattice(5.0, 1.0, seed=0)
    a1 = fluid_shell_lattice(5.0, 1.0, seed=1)
    assert np.array_equal(a0, a0b)
    assert a0.shape == a1.shape
    assert not np.allclose(a0, a1)
    nn = nearest_neighbour_distances(a1)
    assert nn.min() >= 0.55 and 0.85 <= np.median(nn) <= 1.15


def test_fluid_lattice_scan_small_ratios():
    for ratio in np.arange(1.0, 6.01, 0.25):
        p = fluid_shell_lattice(ratio, 1.0, seed=3)
        if len(p) > 1:
            assert nearest_neighbour_distances(p).min() >= 0.55, ratio


@pytest.mark.parametrize(
    "args, name",
    [
        ((0.0, 1.0), "outer_radius"),
        ((-1.0, 1.0), "outer_radius"),
        ((float("nan"), 1.0), "outer_radius"),
        ((float("inf"), 1.0), "outer_radius"),
        ((5.0, 0.0), "spacing"),
        ((5.0, -0.1), "spacing"),
        ((5.0, float("nan")), "spacing"),
        ((5.0, 6.0), "spacing"),
    ],
)
def test_fluid_lattice_errors(args, name):
    with pytest.raises(ValueError, match=name):
        fluid_shell_lattice(*args)


# ---------------------------------------------------------- spatial order
def test_spatial_order_permutation_and_locality():
    p = fluid_shell_lattice(10.7, 1.0)
    rng = np.random.default_rng(42)
    shuffled = p[rng.permutation(len(p))]
    order = spatial_order(shuffled, 1.0)
    assert order.dtype == np.int64
    assert np.array_equal(np.sort(order), np.arange(len(p)))

    def mean_step(q):
        return np.linalg.norm(np.diff(q, axis=0), axis=1).mean()

    assert mean_step(shuffled[order]) < 0.2 * mean_step(shuffled)
    assert np.array_equal(spatial_order(shuffled, 1.0), order)


def test_spatial_order_morton_pattern_and_stability():
    cells = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)], float)
    rev = cells[::-1] + 0.5
    order = spatial_order(rev, 1.0)
    assert np.array_equal(rev[order] - 0.5, cells)  # x fastest, then y, then z
    # 2x2 block at level 2 comes before moving to x = 2
    q = np.array([[2.5, 0.5, 0.5], [1.5, 1.5, 0.5], [0.5, 0.5, 0.5]])
    assert np.array_equal(spatial_order(q, 1.0), [2, 1, 0])
    # ties keep input order
    same = np.random.default_rng(0).uniform(0, 0.9, size=(50, 3))
    assert np.array_equal(spatial_order(same, 1.0), np.arange(50))
    assert spatial_order(np.zeros((0, 3)), 1.0).shape == (0,)


@pytest.mark.parametrize("h", [0.0, -1.0, float("nan")])
def test_spatial_order_bad_cell_size(h):
    with pytest.raises(ValueError, match="cell_size"):
        spatial_order(np.zeros((3, 3)), h)


def test_fluid_shell_count_equals_the_lattice():
    from cellshrink.geometry import fluid_shell_count

    rng = np.random.default_rng(4)
    for _ in range(100):
        radius = rng.uniform(1.0, 40.0)
        spacing = rng.uniform(0.3, min(radius, 5.0))
        assert fluid_shell_count(radius, spacing) == fluid_shell_lattice(radius, spacing).shape[0]
