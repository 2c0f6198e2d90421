"""Wall self-intersection check (cellshrink/physics/intersection.py, docs/verification.md, check 11.5)."""

from __future__ import annotations

import numpy as np
import pytest

from cellshrink.geometry import icosphere, mesh_edges
from cellshrink.physics.intersection import (
    count_triangle_intersections,
    triangle_intersection_pairs,
    triangle_intersection_pairs_bruteforce,
    triangles_intersect,
    wall_self_intersections,
)


def _pairset(p):
    return {(int(a), int(b)) for a, b in p}


def _ref_intersect(P, Q):
    """Independent predicate for generic (non-degenerate, non-coplanar) triangles: Möller's
    interval test. Each triangle's crossing of the other's plane is an interval on the line of
    the two planes; they intersect iff both exist and overlap."""
    n1 = np.cross(P[1] - P[0], P[2] - P[0])
    n2 = np.cross(Q[1] - Q[0], Q[2] - Q[0])
    dq = (Q - P[0]) @ n1
    dp = (P - Q[0]) @ n2
    if np.all(dq > 0) or np.all(dq < 0) or np.all(dp > 0) or np.all(dp < 0):
        return False
    line = np.cross(n1, n2)

    def interval(T, d):
        ts = []
        for i in range(3):
            j = (i + 1) % 3
            if d[i] * d[j] < 0:
                ts.append(line @ (T[i] + (T[j] - T[i]) * d[i] / (d[i] - d[j])))
        return min(ts), max(ts)

    a0, a1 = interval(P, dp)
    b0, b1 = interval(Q, dq)
    return max(a0, b0) <= min(a1, b1)


# --------------------------------------------------------------------------
# predicate
# --------------------------------------------------------------------------
def test_predicate_hand_cases():
    P = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    # piercing
    assert triangles_intersect(P, np.array([[0.2, 0.2, -0.5], [0.3, 0.2, 0.5], [0.2, 0.3, 0.5]]))
    # parallel, above
    assert not triangles_intersect(P, P + [0, 0, 1e-6])
    # crossing the plane outside the triangle (beyond the hypotenuse)
    assert not triangles_intersect(P, np.array([[0.6, 0.6, -0.5], [0.7, 0.6, 0.5], [0.6, 0.7, 0.5]]))
    # edge of Q through the interior of P while Q's vertices are all outside P's outline ("X")
    assert triangles_intersect(P, np.array([[-0.5, 0.25, -0.1], [1.5, 0.25, 0.1], [0.5, 2.0, 1.0]]))
    # vertex of Q touching P's interior counts (touching = intersecting)
    assert triangles_intersect(P, np.array([[0.25, 0.25, 0.0], [0.3, 0.2, 1.0], [0.2, 0.3, 1.0]]))
    # coplanar: overlapping, one inside the other, disjoint
    assert triangles_intersect(P, P + [0.3, 0.3, 0])
    assert triangles_intersect(P, 0.2 * P + [0.1, 0.1, 0])
    assert not triangles_intersect(P, P + [1.2, 1.2, 0])


def test_predicate_against_interval_test_on_random_pairs():
    rng = np.random.default_rng(7)
    hits = 0
    for _ in range(3000):
        P = rng.normal(size=(3, 3))
        Q = rng.normal(size=(3, 3)) * rng.uniform(0.2, 1.5) + rng.normal(scale=0.8, size=3)
        ref = _ref_intersect(P, Q)
        assert triangles_intersect(P, Q) == ref
        assert triangles_intersect(Q, P) == ref
        hits += ref
    assert 300 < hits < 2700  # both outcomes well represented


# --------------------------------------------------------------------------
# meshes
# --------------------------------------------------------------------------
def test_icosphere_clean_and_perturbed():
    v, f = icosphere(3)
    count, first = count_triangle_intersections(v, f)
    assert count == 0 and first.tolist() == [-1, -1]
    rep = wall_self_intersections(v, f)
    assert rep.ok and rep.pair is None
    rng = np.random.default_rng(0)
    edge = np.linalg.norm(v[mesh_edges(f)[:, 0]] - v[mesh_edges(f)[:, 1]], axis=1).mean()
    vp = v + rng.normal(scale=0.1 * edge, size=v.shape)
    assert count_triangle_intersections(vp, f)[0] == 0
    assert triangle_intersection_pairs_bruteforce(vp, f).shape == (0, 2)


def test_two_overlapping_icospheres():
    v, f = icosphere(3)
    v2 = np.vstack([v, v + [1.0, 0.3, 0.1]])
    f2 = np.vstack([f, f + v.shape[0]])
    count, first = count_triangle_intersections(v2, f2)
    assert count > 100
    pairs = triangle_intersection_pairs(v2, f2)
    assert pairs.shape[0] == count
    assert _pairset(pairs) == _pairset(triangle_intersection_pairs_bruteforce(v2, f2))
    assert tuple(first) == tuple(pairs[0])  # lexicographically first
    # every pair has one triangle of each sphere
    assert np.all(pairs[:, 0] < f.shape[0]) and np.all(pairs[:, 1] >= f.shape[0])
    rep = wall_self_intersections(v2, f2)
    assert not rep.ok and rep.count == count and rep.pair == tuple(int(i) for i in first)
    np.testing.assert_array_equal(rep.pair_vertices, v2[f2[list(rep.pair)]])
    assert "self-intersection" in rep.message() and str(rep.pair[0]) in rep.message()


def test_vertex_pushed_through_the_far_side():
    """Vertex w of the unit icosphere n = 3 moved to just outside the far side, 0.3 edge above the
    centroid of triangle T (the one nearest to −w): its fan (the valence(w) triangles around it)
    now spans the sphere and each fan triangle crosses T, near T's centroid, and nothing else."""
    v, f = icosphere(3)
    edges = mesh_edges(f)
    edge = np.linalg.norm(v[edges[:, 0]] - v[edges[:, 1]], axis=1).mean()
    valence = np.bincount(edges.ravel())
    w = int(np.nonzero(valence == 6)[0][5])
    cent = v[f].mean(axis=1)
    T = int(np.argmax(cent @ -v[w]))
    nT = np.cross(v[f[T, 1]] - v[f[T, 0]], v[f[T, 2]] - v[f[T, 0]])
    nT /= np.linalg.norm(nT)
    vp = v.copy()
    vp[w] = cent[T] + 0.3 * edge * nT
    fan = np.nonzero((f == w).any(axis=1))[0]
    assert fan.size == 6
    expected = {(min(int(t), T), max(int(t), T)) for t in fan}
    pairs = triangle_intersection_pairs(vp, f)
    assert _pairset(pairs) == expected
    assert _pairset(triangle_intersection_pairs_bruteforce(vp, f)) == expected
    count, first = count_triangle_intersections(vp, f)
    assert count == 6 and tuple(first) == min(expected)
    rep = wall_self_intersections(vp, f)
    assert rep.count == 6 and rep.pair == min(expected) and T in rep.pair


def test_shared_vertex_pairs_are_skipped():
    """Two triangles that share a vertex and overlap beyond it (a fold in one fan) are not reported;
    the same geometry with the vertex duplicated is."""
    v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0.2, 0.2, -0.5], [0.5, 0.5, 0.8], [0.0, 0, 0]])
    shared = np.array([[0, 1, 2], [0, 3, 4]])
    assert count_triangle_intersections(v, shared)[0] == 0
    apart = np.array([[0, 1, 2], [5, 3, 4]])
    assert count_triangle_intersections(v, apart)[0] == 1


def _soup(rng, n_tri, n_big, share):
    cent = rng.uniform(0, 1, size=(n_tri, 3))
    size = np.where(np.arange(n_tri) < n_big, 0.4, 0.07)[:, None, None]
    verts = (cent[:, None, :] + size * rng.normal(size=(n_tri, 3, 3))).reshape(-1, 3)
    tris = np.arange(3 * n_tri).reshape(n_tri, 3)
    # some triangles reuse a vertex of their nearest neighbour: shared-vertex pairs to skip
    for t in rng.choice(n_tri, size=share, replace=False):
        d = np.linalg.norm(cent - cent[t], axis=1)
        d[t] = np.inf
        u = int(np.argmin(d))
        new = tris[u, rng.integers(3)]
        if new not in tris[t]:  # keep every triangle non-degenerate
            tris[t, rng.integers(3)] = new
    return verts, tris


@pytest.mark.parametrize("seed,n_tri,n_big", [(0, 300, 0), (1, 400, 5), (2, 200, 20)])
def test_grid_equals_bruteforce_on_random_soups(seed, n_tri, n_big):
    rng = np.random.default_rng(seed)
    verts, tris = _soup(rng, n_tri, n_big, share=n_tri // 5)
    grid = triangle_intersection_pairs(verts, tris)
    brute = triangle_intersection_pairs_bruteforce(verts, tris)
    assert len(grid) > 20
    assert _pairset(grid) == _pairset(brute)
    assert len(grid) == len(_pairset(grid))  # no duplicate
    count, first = count_triangle_intersections(verts, tris)
    assert count == len(grid) and tuple(first) == min(_pairset(grid))
    # and both agree with the independent predicate on every pair sharing no vertex
    P = verts[tris]
    lo, hi = P.min(axis=1), P.max(axis=1)
    overlap = np.all((lo[:, None] <= hi[None]) & (lo[None] <= hi[:, None]), axis=2)
    ref = set()
    for s, t in zip(*np.nonzero(np.triu(overlap, 1))):
        if not set(tris[s]) & set(tris[t]) and _ref_intersect(P[s], P[t]):
            ref.add((int(s), int(t)))
    assert _pairset(grid) == ref


def test_bad_input():
    v, f = icosphere(1)
    with pytest.raises(ValueError):
        wall_self_intersections(v[:, :2], f)
    with pytest.raises(ValueError):
        wall_self_intersections(v, f + v.shape[0])
    assert wall_self_intersections(v, f[:1]).ok
    assert count_triangle_intersections(v, f[:0].copy())[0] == 0
