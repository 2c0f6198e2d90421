"""Tests of the cell-linked-list neighbour search against an O(N^2) reference."""

import math

import numba
import numpy as np
import pytest

from cellshrink.physics import neighbours as nb
from cellshrink.physics.neighbours import (
    brute_force_pairs,
    build_neighbour_list,
    max_displacement_sq,
    neighbour_stats,
    pairs_from_csr,
)


def _random_cube(n, wall_frac=0.3, seed=0, side=1.0, shift=0.0):
    rng = np.random.default_rng(seed)
    x = rng.uniform(0.0, side, (n, 3)) + shift
    w = (rng.random(n) < wall_frac).astype(np.uint8)
    return x, w


def _sphere_cell(n_fluid=1500, n_wall=600, radius=1.0, seed=1):
    """Fluid uniformly inside a ball, wall on a slightly larger sphere."""
    rng = np.random.default_rng(seed)
    p = rng.uniform(-radius, radius, (4 * n_fluid, 3))
    p = p[(p**2).sum(1) < radius**2][:n_fluid]
    k = np.arange(n_wall) + 0.5
    phi = np.arccos(1.0 - 2.0 * k / n_wall)
    th = np.pi * (1.0 + 5.0**0.5) * k
    s = 1.07 * radius * np.stack(
        [np.cos(th) * np.sin(phi), np.sin(th) * np.sin(phi), np.cos(phi)], 1)
    x = np.vstack([p, s])
    w = np.r_[np.zeros(len(p), np.uint8), np.ones(n_wall, np.uint8)]
    perm = rng.permutation(len(x))  # mix fluid and wall indices
    return x[perm], w[perm]


def _lattice(n_side, spacing, origin=0.0):
    g = origin + spacing * np.arange(n_side, dtype=np.float64)
    X, Y, Z = np.meshgrid(g, g, g, indexing="ij")
    return np.stack([X.ravel(), Y.ravel(), Z.ravel()], 1)


def _check_structure(start, nbr, n):
    assert start.dtype == np.int64 and start.shape == (n + 1,)
    assert nbr.dtype == np.int32 and nbr.shape == (start[-1],)
    assert start[0] == 0 and np.all(np.diff(start) >= 0)
    for i in range(n):
        s = nbr[start[i]:start[i + 1]]
        assert np.all(np.diff(s) > 0), "slice not strictly ascending"


def _assert_matches_brute(x, w, cff, cfw, cww=0.0):
    start, nbr, n_cells = build_neighbour_list(x, w, cff, cfw, cww)
    _check_structure(start, nbr, len(x))
    got = pairs_from_csr(start, nbr)
    ref = brute_force_pairs(x, w, cff, cfw, cww)
    assert got.shape == ref.shape
    np.testing.assert_array_equal(got, ref)
    return start, nbr, n_cells


# ---------------------------------------------------------------- equality
@pytest.mark.parametrize("n", [500, 2000])
@pytest.mark.parametrize("cff,cfw", [(0.12, 0.07), (0.08, 0.15)])
def test_random_cube_matches_brute_force(n, cff, cfw):
    x, w = _random_cube(n, seed=n)
    start, nbr, _ = _assert_matches_brute(x, w, cff, cfw)
    assert start[-1] > 0


@pytest.mark.parametrize("cww", [0.03, 0.09, 0.2])
def test_wall_wall_pairs_match_brute_force(cww):
    """The self-contact pairs of a folded wall (wall-wall cutoff), below, between and above the others."""
    x, w = _random_cube(1500, wall_frac=0.5, seed=11)
    start, nbr, _ = _assert_matches_brute(x, w, 0.12, 0.07, cww)
    pairs = pairs_from_csr(start, nbr)
    both_wall = (w[pairs[:, 0]] == 1) & (w[pairs[:, 1]] == 1)
    assert both_wall.sum() > 50
    d = np.linalg.norm(x[pairs[both_wall, 0]] - x[pairs[both_wall, 1]], axis=1)
    assert d.max() < cww
    # without the wall-wall cutoff the list holds none, and the other pairs are the same
    s0, n0, _ = build_neighbour_list(x, w, 0.12, 0.07)
    assert np.array_equal(pairs_from_csr(s0, n0), pairs[~both_wall])


def test_negative_coordinates():
    x, w = _random_cube(1000, side=2.0, shift=-7.3, seed=3)
    _assert_matches_brute(x, w, 0.25, 0.18)


def test_spherical_cell_layout():
    x, w = _sphere_cell()
    start, nbr, _ = _assert_matches_brute(x, w, 0.25, 0.15)
    mf, xf, mw, xw = neighbour_stats(start, w)
    assert mf > 10 and mw > 0


@pytest.mark.parametrize("sub", [1, 3])
def test_other_cell_sizes(monkeypatch, sub):
    monkeypatch.setattr(nb, "SUB", sub)
    x, w = _sphere_cell(800, 300, seed=4)
    _assert_matches_brute(x, w, 0.3, 0.2)
    xl = _lattice(6, 0.5)
    _assert_matches_brute(xl, np.zeros(len(xl), np.uint8), 1.0, 1.0)


# ------------------------------------------------------- exact cutoff distance
def test_lattice_spacing_equal_to_cutoff_is_not_neighbour():
    x = _lattice(6, 1.0, origin=-2.0)
    w = np.zeros(len(x), np.uint8)
    start, nbr, _ = _assert_matches_brute(x, w, 1.0, 1.0)
    assert start[-1] == 0
    # Half spacing: nearest neighbours (d=0.5, 0.707, 0.866) in, d=1 out.
    x2 = _lattice(7, 0.5)
    start2, _, _ = _assert_matches_brute(x2, np.zeros(len(x2), np.uint8), 1.0, 1.0)
    centre = np.flatnonzero((x2 == 1.5).all(1))[0]
    assert start2[centre + 1] - start2[centre] == 26


def test_just_below_cutoff_is_neighbour():
    x = _lattice(5, 1.0)
    w = np.zeros(len(x), np.uint8)
    cut = np.nextafter(1.0, 2.0)
    start, _, _ = _assert_matches_brute(x, w, cut, cut)
    centre = np.flatnonzero((x == 2.0).all(1))[0]
    assert start[centre + 1] - start[centre] == 6
    # and with walls: fluid-wall at exactly cutoff_fw excluded, just below in.
    w2 = (np.arange(len(x)) % 2).astype(np.uint8)
    s_eq, _, _ = _assert_matches_brute(x, w2, 3.0, 1.0)
    s_lt, _, _ = _assert_matches_brute(x, w2, 3.0, cut)
    assert s_lt[-1] > s_eq[-1]


def test_inexact_spacing_matches_brute_force():
    # 0.1 is not representable: the computed d2 straddles cutoff^2.
    for cut in (0.1, 0.2, math.sqrt(2) * 0.1):
        x = _lattice(8, 0.1, origin=-0.35)
        w = (np.arange(len(x)) % 3 == 0).astype(np.uint8)
        _assert_matches_brute(x, w, cut, cut)
        _assert_matches_brute(x, w, cut, 0.1)


# ------------------------------------------------------------- properties
def test_symmetric_no_self_no_wall_wall_and_cutoffs():
    x, w = _random_cube(1500, seed=7)
    cff, cfw = 0.13, 0.06
    start, nbr, _ = build_neighbour_list(x, w, cff, cfw)
    pairs = pairs_from_csr(start, nbr)
    i, j = pairs[:, 0], pairs[:, 1]
    assert np.all(i != j)
    assert not np.any((w[i] == 1) & (w[j] == 1))
    fwd = set(map(tuple, pairs))
    assert fwd == {(b, a) for a, b in fwd}
    d = np.sqrt(((x[i] - x[j]) ** 2).sum(1))
    mixed = w[i] != w[j]
    assert np.all(d[mixed] < cfw + 1e-12)
    assert np.all(d[~mixed] < cff + 1e-12)
    assert np.any(d[~mixed] > cfw)  # the larger fluid cutoff is used


def test_thread_count_independence():
    x, w = _sphere_cell(3000, 1000, seed=11)
    old = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        s1, n1, c1 = build_neighbour_list(x, w, 0.2, 0.12)
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        s2, n2, c2 = build_neighbour_list(x, w, 0.2, 0.12)
    finally:
        numba.set_num_threads(old)
    np.testing.assert_array_equal(s1, s2)
    np.testing.assert_array_equal(n1, n2)
    assert c1 == c2


# ------------------------------------------------------------- degenerate
def test_empty_and_single():
    start, nbr, _ = build_neighbour_list(np.zeros((0, 3)), np.zeros(0, np.uint8), 1.0, 1.0)
    assert start.tolist() == [0] and nbr.size == 0 and nbr.dtype == np.int32
    start, nbr, n_cells = build_neighbour_list(np.array([[1.0, -2.0, 3.0]]), np.zeros(1, np.uint8), 1.0, 1.0)
    assert start.tolist() == [0, 0] and nbr.size == 0 and n_cells >= 1


def test_coincident_points():
    x = np.full((60, 3), 0.25)
    w = np.zeros(60, np.uint8)
    w[:20] = 1
    start, nbr, _ = _assert_matches_brute(x, w, 0.1, 0.1)
    cnt = np.diff(start)
    assert np.all(cnt[w == 1] == 40) and np.all(cnt[w == 0] == 59)


def test_all_in_one_cell():
    x, w = _random_cube(300, side=1e-3, seed=5)
    start, _, _ = _assert_matches_brute(x, w, 1.0, 0.5)
    cnt = np.diff(start)
    n_f = int((w == 0).sum())
    assert np.all(cnt[w == 0] == n_f - 1 + (w == 1).sum())


def test_huge_spread_with_far_points():
    x, w = _random_cube(600, seed=9)
    far = np.array([[1e9, 0, 0], [-1e9, 5e8, 0], [0, 0, 3e9], [1e9, 0, 1e-3]])
    x = np.vstack([x, far])
    w = np.r_[w, [0, 1, 0, 0]].astype(np.uint8)
    _, _, n_cells = _assert_matches_brute(x, w, 0.1, 0.07)
    assert n_cells <= nb.MAX_CELLS
    # tiny cutoff vs a moderately large box: grid capped, still exact
    x2, w2 = _random_cube(2000, side=100.0, seed=10)
    _, _, n_cells2 = _assert_matches_brute(x2, w2, 2.0, 1.5)
    assert n_cells2 <= nb.MAX_CELLS


def test_only_walls_have_no_neighbours():
    x, _ = _random_cube(200, seed=2)
    start, nbr, _ = build_neighbour_list(x, np.ones(200, np.uint8), 0.5, 0.5)
    assert start[-1] == 0 and nbr.size == 0


# ------------------------------------------------------------- errors
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_positions_raise(bad):
    x, w = _random_cube(10)
    x[3, 1] = bad
    with pytest.raises(ValueError, match="x"):
        build_neighbour_list(x, w, 0.1, 0.1)


@pytest.mark.parametrize("bad", [0.0, -1.0, np.nan, np.inf])
def test_bad_cutoffs_raise(bad):
    x, w = _random_cube(10)
    with pytest.raises(ValueError, match="cutoff_ff"):
        build_neighbour_list(x, w, bad, 0.1)
    with pytest.raises(ValueError, match="cutoff_fw"):
        build_neighbour_list(x, w, 0.1, bad)


def test_bad_shapes_raise():
    with pytest.raises(ValueError, match="x"):
        build_neighbour_list(np.zeros((5, 2)), np.zeros(5, np.uint8), 1.0, 1.0)
    with pytest.raises(ValueError, match="is_wall"):
        build_neighbour_list(np.zeros((5, 3)), np.zeros(4, np.uint8), 1.0, 1.0)
    with pytest.raises(ValueError, match="is_wall"):
        build_neighbour_list(np.zeros((2, 3)), np.array([0, 2]), 1.0, 1.0)


# ------------------------------------------------------------- helpers
def test_max_displacement_sq_matches_numpy():
    rng = np.random.default_rng(0)
    x_ref = rng.normal(size=(1000, 3))
    x = x_ref + rng.normal(scale=0.01, size=x_ref.shape)
    d = x - x_ref
    ref = (d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2]).max()
    assert max_displacement_sq(x, x_ref) == ref
    assert max_displacement_sq(x_ref, x_ref) == 0.0
    assert max_displacement_sq(np.zeros((0, 3)), np.zeros((0, 3))) == 0.0


def test_neighbour_stats():
    start = np.array([0, 3, 5, 5, 6], np.int64)  # counts 3, 2, 0, 1
    w = np.array([0, 1, 0, 1], np.uint8)
    assert neighbour_stats(start, w) == (1.5, 3, 1.5, 2)
    assert neighbour_stats(start, np.zeros(4, np.uint8)) == (1.5, 3, 0.0, 0)
    assert neighbour_stats(np.zeros(1, np.int64), np.zeros(0, np.uint8)) == (0.0, 0, 0.0, 0)


def test_fluid_ends_split_each_slice_into_fluid_then_wall():
    """The pair passes loop over a fluid particle's fluid entries, then its wall entries
    (docs/model.md D17): with the fluid numbered first, each sorted slice splits at fluid_ends."""
    x, w = _sphere_cell(1500, 600, seed=5)
    order = np.argsort(w, kind="stable")  # fluid first, as in the engine
    x, w = x[order], w[order]
    n_fluid = int(np.count_nonzero(w == 0))
    start, nbr = build_neighbour_list(x, w, 0.2, 0.12)[:2]
    got = nb.fluid_ends(start, nbr, n_fluid)
    expected = np.array([start[i] + np.count_nonzero(nbr[start[i]:start[i + 1]] < n_fluid)
                         for i in range(n_fluid)])
    np.testing.assert_array_equal(got, expected)
    fluid_with_wall = [i for i in range(n_fluid) if got[i] < start[i + 1]]
    assert len(fluid_with_wall) > 50, "the cloud must have fluid particles with wall neighbours"
    # everything before the end is fluid and everything after it wall
    for i in fluid_with_wall:
        assert np.all(nbr[start[i]:got[i]] < n_fluid) and np.all(nbr[got[i]:start[i + 1]] >= n_fluid)
