"""Wall self-contact (cellshrink/physics/self_contact.py, docs/verification.md, check 11.5): pair law, strength,
2-ring exclusion and the O(N_w²) reference loop."""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import pytest

from cellshrink.geometry import icosphere, mesh_edges
from cellshrink.physics.self_contact import (
    SelfContactLaw,
    is_excluded,
    self_contact_energy_bruteforce,
    self_contact_force,
    self_contact_forces_bruteforce,
    self_contact_potential,
    self_contact_stiffness,
    self_contact_strength,
    self_contact_strength_smeared,
    sheet_contact_load,
    wall_exclusion_csr,
)
from cellshrink.theory import solve_stretch_at_radius

# apple-like numbers: rest bond of the n = 4 wall (D0 = 150 µm, λ_fresh = 1.842), P_T0, G T0
A_REST = 3.07e-6
AREA_PP = math.sqrt(3.0) / 2.0 * A_REST**2
P_T0 = 2e5
G_T0 = 18e6 * 126e-9
K_TEST = 4.85  # N/m, about the strength for r_min_ratio = 0.5 at these numbers


# --------------------------------------------------------------------------
# pair law
# --------------------------------------------------------------------------
def test_force_is_minus_energy_gradient():
    d_c, k = A_REST, K_TEST
    h = 1e-6 * d_c
    for s in np.linspace(0.02, 0.98, 25):
        r = s * d_c
        fd = -(self_contact_potential(r + h, d_c, k) - self_contact_potential(r - h, d_c, k)) / (2 * h)
        f = self_contact_force(r, d_c, k)
        assert f > 0.0
        assert abs(fd - f) <= 1e-6 * abs(f)
        kd = -(self_contact_force(r + h, d_c, k) - self_contact_force(r - h, d_c, k)) / (2 * h)
        assert abs(kd - self_contact_stiffness(r, d_c, k)) <= 1e-6 * abs(kd)
    # the formula itself
    assert self_contact_force(0.25 * d_c, d_c, k) == pytest.approx(k * d_c * 0.75**2, rel=1e-14)
    assert self_contact_potential(0.25 * d_c, d_c, k) == pytest.approx(k * d_c**2 * 0.75**3 / 3, rel=1e-14)


def test_zero_at_and_beyond_cutoff_and_continuous():
    d_c, k = A_REST, K_TEST
    for r in (d_c, 1.0000001 * d_c, 1.5 * d_c, 10 * d_c):
        assert self_contact_force(r, d_c, k) == 0.0
        assert self_contact_potential(r, d_c, k) == 0.0
        assert self_contact_stiffness(r, d_c, k) == 0.0
    fmax = k * d_c
    for eps in (1e-4, 1e-6, 1e-8):
        r = (1.0 - eps) * d_c
        # force ~ eps², stiffness ~ eps, energy ~ eps³: no jump of any of them at d_c
        assert self_contact_force(r, d_c, k) <= 1.01 * fmax * eps**2
        assert self_contact_stiffness(r, d_c, k) <= 1.01 * 2 * k * eps
        assert self_contact_potential(r, d_c, k) <= 1.01 * k * d_c**2 * eps**3 / 3
    assert self_contact_stiffness(0.0, d_c, k) == pytest.approx(2 * k)


# --------------------------------------------------------------------------
# strength
# --------------------------------------------------------------------------
def test_strength_formula_hollow_site():
    """k = P A_p / Φ_min with Φ_min the hollow-site sum 3 d_c (1 − r/d_c)² h/r (d_c = a)."""
    a = A_REST
    for s in (0.5, 0.6, 0.7):
        h = s * a
        r = math.sqrt(h * h + a * a / 3)
        phi_hollow = 3 * a * (1 - r / a) ** 2 * h / r
        k = self_contact_strength(P_T0, AREA_PP, a, s)
        assert k == pytest.approx(P_T0 * AREA_PP / phi_hollow, rel=1e-12)
        # the hollow is the weakest registration: on-top and bridge carry more
        assert sheet_contact_load(h, AREA_PP, a, (0.0, 0.0)) > 1.5 * phi_hollow
        assert sheet_contact_load(h, AREA_PP, a, (0.5 * a, 0.0)) > phi_hollow
        # smeared-sheet estimate under-designs
        assert self_contact_strength_smeared(P_T0, AREA_PP, a, s) < k
    assert self_contact_strength(P_T0, AREA_PP, a, 0.5) == pytest.approx(4.8514, rel=1e-4)


def test_strength_rejects_impossible_or_unstable_gaps():
    a = A_REST
    with pytest.raises(ValueError, match="hollow"):
        self_contact_strength(P_T0, AREA_PP, a, 0.85)  # > sqrt(1 − 1/3) = 0.816
    with pytest.raises(ValueError, match="unstable"):
        self_contact_strength(P_T0, AREA_PP, a, 0.2)
    with pytest.raises(ValueError):
        self_contact_strength(-1.0, AREA_PP, a, 0.5)
    with pytest.raises(ValueError):
        self_contact_strength(P_T0, AREA_PP, a, 1.0)


# --------------------------------------------------------------------------
# exclusion list
# --------------------------------------------------------------------------
def _bfs_two_rings(n, edges):
    adj = [[] for _ in range(n)]
    for i, j in edges:
        adj[i].append(j)
        adj[j].append(i)
    out = []
    for s in range(n):
        dist = {s: 0}
        q = deque([s])
        while q:
            u = q.popleft()
            if dist[u] == 2:
                continue
            for w in adj[u]:
                if w not in dist:
                    dist[w] = dist[u] + 1
                    q.append(w)
        out.append(sorted(v for v, d in dist.items() if 1 <= d <= 2))
    return out


@pytest.mark.parametrize("n", [2, 3])
def test_exclusion_equals_bfs(n):
    v, f = icosphere(n)
    e = mesh_edges(f)
    start, other = wall_exclusion_csr(v.shape[0], e)
    assert start.dtype == np.int64 and other.dtype == np.int64
    assert start.shape == (v.shape[0] + 1,)
    ref = _bfs_two_rings(v.shape[0], e)
    for w in range(v.shape[0]):
        assert other[start[w]:start[w + 1]].tolist() == ref[w]
    # 5-valent vertices: 5 + 10; 6-valent: 6 + 12, or 6 + 11 next to a 5-valent one
    assert set(np.diff(start).tolist()) == {15, 17, 18}
    if n == 2:
        refset = [set(r) for r in ref]
        for i in range(v.shape[0]):
            for j in range(v.shape[0]):
                assert is_excluded(i, j, start, other) == (j in refset[i])


@pytest.mark.parametrize("n", [2, 4])
def test_one_ring_exclusion_is_the_bonded_neighbours_and_leaves_a_compressed_sphere_free(n):
    """The engine's default (wall.self_contact_exclusion = 1, D12): only bonded neighbours are
    excluded. On an icosphere the nearest non-bonded pair is ≥ 1.48 mean bonds apart, so with
    d_c = one mean rest bond a sphere uniformly compressed to 0.67 of its rest size feels nothing."""
    v, f = icosphere(n)
    e = mesh_edges(f)
    start, other = wall_exclusion_csr(v.shape[0], e, rings=1)
    bonded: list[set[int]] = [set() for _ in range(v.shape[0])]  # each vertex's bonded neighbours, from the edges
    for i, j in e.tolist():
        bonded[i].add(j)
        bonded[j].add(i)
    for w in range(v.shape[0]):
        assert other[start[w]:start[w + 1]].tolist() == sorted(bonded[w])
    mean_bond = np.linalg.norm(v[e[:, 1]] - v[e[:, 0]], axis=1).mean()
    x = np.vstack([np.zeros((2, 3)), 0.68 * v])
    f_out = _forces(x, 2, v.shape[0], mean_bond, K_TEST, start, other)
    assert np.all(f_out == 0.0)
    assert np.abs(_forces(np.vstack([np.zeros((2, 3)), 0.6 * v]), 2, v.shape[0], mean_bond, K_TEST,
                          start, other)).max() > 0
    with pytest.raises(ValueError, match="rings"):
        wall_exclusion_csr(v.shape[0], e, rings=3)


def test_exclusion_small_chain():
    start, other = wall_exclusion_csr(5, np.array([[0, 1], [1, 2], [2, 3], [3, 4]]))
    assert [other[start[w]:start[w + 1]].tolist() for w in range(5)] == [[1, 2], [0, 2, 3], [0, 1, 3, 4],
                                                                        [1, 2, 4], [2, 3]]
    with pytest.raises(ValueError):
        wall_exclusion_csr(3, np.array([[0, 3]]))


# --------------------------------------------------------------------------
# reference loop
# --------------------------------------------------------------------------
def _forces(x, n_fluid, n_wall, d_c, k, start, other):
    out = np.full((n_wall, 3), np.nan)
    self_contact_forces_bruteforce(x, n_fluid, n_wall, d_c, k, start, other, out)
    return out


def _no_exclusion(n_wall):
    return np.zeros(n_wall + 1, np.int64), np.zeros(0, np.int64)


def _pairwise_reference(xw, d_c, k, excluded):
    """Σ over unordered non-excluded pairs, +f on i and −f on j (equal and opposite by construction)."""
    n = xw.shape[0]
    f = np.zeros((n, 3))
    npairs = 0
    for i in range(n):
        for j in range(i + 1, n):
            if j in excluded[i]:
                continue
            d = xw[i] - xw[j]
            r = math.sqrt(d @ d)
            if 0 < r < d_c:
                fij = (k * d_c * (1 - r / d_c) ** 2 / r) * d
                f[i] += fij
                f[j] -= fij
                npairs += 1
    return f, npairs


def test_two_particles_equal_and_opposite_with_fluid_offset():
    d_c, k = A_REST, K_TEST
    rng = np.random.default_rng(1)
    n_fluid = 3
    x = rng.normal(size=(5, 3)) * 1e-5
    x[n_fluid + 1] = x[n_fluid] + np.array([0.3, -0.2, 0.4]) * d_c
    start, other = _no_exclusion(2)
    f = _forces(x, n_fluid, 2, d_c, k, start, other)
    np.testing.assert_array_equal(f[0], -f[1])
    d = x[n_fluid] - x[n_fluid + 1]
    r = np.linalg.norm(d)
    np.testing.assert_allclose(f[0], k * d_c * (1 - r / d_c) ** 2 * d / r, rtol=1e-14)
    # bonded pair: excluded, no force
    start, other = wall_exclusion_csr(2, np.array([[0, 1]]))
    np.testing.assert_array_equal(_forces(x, n_fluid, 2, d_c, k, start, other), 0.0)


def test_chain_only_unexcluded_pair_acts():
    """Chain 0-1-2-3 folded into a ball of radius < d_c/2: only the pair (0, 3), 3 bonds apart, acts."""
    d_c, k = A_REST, K_TEST
    rng = np.random.default_rng(2)
    x = rng.uniform(-0.2, 0.2, size=(4, 3)) * d_c
    start, other = wall_exclusion_csr(4, np.array([[0, 1], [1, 2], [2, 3]]))
    f = _forces(x, 0, 4, d_c, k, start, other)
    np.testing.assert_array_equal(f[1], 0.0)
    np.testing.assert_array_equal(f[2], 0.0)
    d = x[0] - x[3]
    r = np.linalg.norm(d)
    np.testing.assert_allclose(f[0], k * d_c * (1 - r / d_c) ** 2 * d / r, rtol=1e-14)
    np.testing.assert_array_equal(f[3], -f[0])


@pytest.fixture(scope="module")
def squashed():
    """Icosphere n = 2 of radius 3 a (edges ≈ 0.9 a) flattened to z·0.15 (a pancake whose faces
    are 0.9 a apart at the centre), plus a little noise: ~300 non-excluded pairs inside d_c."""
    rng = np.random.default_rng(3)
    v, f = icosphere(2)
    e = mesh_edges(f)
    x = v * 3 * A_REST
    x[:, 2] *= 0.15
    x += rng.normal(scale=0.05 * A_REST, size=x.shape)
    n_fluid = 7
    xg = np.vstack([rng.normal(size=(n_fluid, 3)), x])
    start, other = wall_exclusion_csr(v.shape[0], e)
    return xg, n_fluid, v.shape[0], start, other


def test_gather_equals_pairwise_reference_zero_net_force_and_torque(squashed):
    x, n_fluid, n_wall, start, other = squashed
    d_c, k = A_REST, K_TEST
    f = _forces(x, n_fluid, n_wall, d_c, k, start, other)
    excluded = [set(other[start[w]:start[w + 1]].tolist()) for w in range(n_wall)]
    ref, npairs = _pairwise_reference(x[n_fluid:], d_c, k, excluded)
    assert npairs > 200
    scale = np.abs(ref).max()
    np.testing.assert_allclose(f, ref, rtol=0, atol=1e-12 * scale)
    total = np.abs(f).sum()
    assert np.abs(f.sum(axis=0)).max() <= 1e-13 * total
    torque = np.cross(x[n_fluid:], f).sum(axis=0)
    assert np.abs(torque).max() <= 1e-13 * total * np.abs(x[n_fluid:]).max()
    # without the exclusion the bonded and 2-ring pairs would push: the list matters here
    s0, o0 = _no_exclusion(n_wall)
    assert np.abs(_forces(x, n_fluid, n_wall, d_c, k, s0, o0) - f).max() > 0.1 * scale


def test_forces_are_minus_energy_gradient(squashed):
    x, n_fluid, n_wall, start, other = squashed
    d_c, k = A_REST, K_TEST
    f = _forces(x, n_fluid, n_wall, d_c, k, start, other)
    e0 = self_contact_energy_bruteforce(x, n_fluid, n_wall, d_c, k, start, other)
    assert e0 > 0
    h = 1e-6 * d_c
    order = np.argsort(-np.abs(f).max(axis=1))
    for w in order[:8]:
        for c in range(3):
            xp = x.copy()
            xm = x.copy()
            xp[n_fluid + w, c] += h
            xm[n_fluid + w, c] -= h
            fd = -(self_contact_energy_bruteforce(xp, n_fluid, n_wall, d_c, k, start, other)
                   - self_contact_energy_bruteforce(xm, n_fluid, n_wall, d_c, k, start, other)) / (2 * h)
            assert abs(fd - f[w, c]) <= 1e-6 * np.abs(f[w]).max()


def test_only_excluded_pairs_inside_cutoff_gives_no_force():
    """Unit icosphere n = 3 with d_c just below its smallest non-excluded distance: every pair
    inside d_c is a 1-ring or 2-ring pair, so the force is exactly zero (and not without the list)."""
    v, f = icosphere(3)
    e = mesh_edges(f)
    start, other = wall_exclusion_csr(v.shape[0], e)
    dist = np.linalg.norm(v[:, None] - v[None], axis=2)
    mask = np.ones_like(dist, dtype=bool)
    for w in range(v.shape[0]):
        mask[w, other[start[w]:start[w + 1]]] = False
    np.fill_diagonal(mask, False)
    d_c = 0.999 * dist[mask].min()
    assert (dist[~mask] < d_c).sum() > 10 * v.shape[0]  # all 1-rings and most 2-rings are inside d_c
    np.testing.assert_array_equal(_forces(v, 0, v.shape[0], d_c, 1.0, start, other), 0.0)
    assert self_contact_energy_bruteforce(v, 0, v.shape[0], d_c, 1.0, start, other) == 0.0
    s0, o0 = _no_exclusion(v.shape[0])
    assert np.abs(_forces(v, 0, v.shape[0], d_c, 1.0, s0, o0)).max() > 0


@pytest.mark.parametrize("n", [3, 4])
def test_no_force_on_undeformed_icosphere(n):
    """Apple wall: laid out at R = D0/2 = 75 µm with λ_fresh from the wall law, rest bonds
    l0 = laid-out/λ_fresh. d_c = the longest rest bond; at every stretch ≥ 1 (the rest sphere,
    R_r = 75 µm/λ_fresh, and the laid-out sphere) no wall particle feels a self-contact force.
    Geometry: the nearest non-excluded pair of the unit icosphere is ≥ 2.1 × its longest edge."""
    lam_fresh = solve_stretch_at_radius(P_T0, 18e6, 126e-9, 75e-6)
    assert lam_fresh == pytest.approx(1.842, abs=1e-3)
    v, f = icosphere(n)
    e = mesh_edges(f)
    start, other = wall_exclusion_csr(v.shape[0], e)
    r_rest = 75e-6 / lam_fresh
    l0 = np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1) * r_rest
    d_c = l0.max()
    if n == 4:
        assert l0.mean() == pytest.approx(A_REST, rel=2e-3)
    k = self_contact_strength(P_T0, AREA_PP, d_c, 0.5)
    for stretch in (1.0, 1.2, lam_fresh):
        x = v * r_rest * stretch
        np.testing.assert_array_equal(_forces(x, 0, v.shape[0], d_c, k, start, other), 0.0)
        assert self_contact_energy_bruteforce(x, 0, v.shape[0], d_c, k, start, other) == 0.0
    # the margin: 2.1 × longest edge, so also no force for d_c up to 2 longest rest bonds
    x = v * r_rest
    np.testing.assert_array_equal(_forces(x, 0, v.shape[0], 2.0 * d_c, k, start, other), 0.0)


# --------------------------------------------------------------------------
# pressed sheets
# --------------------------------------------------------------------------
def _sheet(nx, ny, a):
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    x = (i + 0.5 * (j % 2)) * a
    y = j * (math.sqrt(3.0) / 2.0) * a
    return np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)


def _min_image(d, box):
    return d - box * np.round(d / box)


def _press_sheets(r_min_ratio, zeta, seed, steps=3000, nx=4, ny=4):
    """Two periodic triangular sheets (spacing a = d_c = 3.07 µm, nx × ny particles each, bonded by
    the neo-Hookean wall law W1 with apple G T0), the top one shifted in-plane by a random offset and
    placed d_c above the bottom one at rest; then each particle is loaded by P_T0·A_p towards the other
    sheet (a step load) and the pair is relaxed by damped velocity Verlet (damping ratio ``zeta`` of the
    normal contact mode at the design gap). Periodic images (3 × 3 tiles) go into the reference loop;
    each real particle excludes its own sheet (a flat sheet's own non-excluded particles are ≥ 2.6 a
    away anyway). Returns the final plane gap, the final and the smallest-ever inter-sheet particle
    distance (all / d_c) and the in-plane distances of top particles to their nearest bottom ones."""
    rng = np.random.default_rng(seed)
    a = d_c = A_REST
    load = P_T0 * AREA_PP
    k = self_contact_strength(P_T0, AREA_PP, d_c, r_min_ratio)
    box = np.array([nx * a, ny * math.sqrt(3.0) / 2.0 * a])
    s0 = _sheet(nx, ny, a)
    n = s0.shape[0]
    d = _min_image(s0[:, None, :2] - s0[None, :, :2], box)
    bi, bj = np.nonzero(np.triu(np.abs(np.linalg.norm(d, axis=2) - a) < 1e-6 * a))
    assert bi.size == 3 * n
    bonds = np.concatenate([np.stack([bi, bj], 1), np.stack([bi, bj], 1) + n])
    area_b = a * a / (2.0 * math.sqrt(3.0))  # one third of the two adjacent triangles
    shift = rng.uniform(0.0, 1.0, 2) * np.array([a, math.sqrt(3.0) * a])
    x = np.concatenate([s0, s0 + [shift[0], shift[1], d_c]])
    x[:, :2] += rng.normal(scale=0.02 * a, size=(2 * n, 2))
    v = np.zeros_like(x)
    tiles = [(0, 0)] + [(i, j) for i in (-1, 0, 1) for j in (-1, 0, 1) if (i, j) != (0, 0)]
    offs = np.array([[i * box[0], j * box[1], 0.0] for i, j in tiles])
    n_ext = 2 * n * len(tiles)
    cols = np.arange(n_ext).reshape(len(tiles), 2, n)
    rows = [np.sort(cols[:, p // n, :].ravel()[cols[:, p // n, :].ravel() != p]) for p in range(2 * n)]
    cnt = np.zeros(n_ext + 1, np.int64)
    cnt[1:2 * n + 1] = [r.size for r in rows]
    excl_start = np.cumsum(cnt)
    excl_other = np.concatenate(rows).astype(np.int64)
    f_ext = np.zeros_like(x)
    f_ext[:n, 2] = load
    f_ext[n:, 2] = -load
    buf = np.zeros((n_ext, 3))

    def forces(x):
        xe = (x[None] + offs[:, None]).reshape(-1, 3)
        self_contact_forces_bruteforce(xe, 0, n_ext, d_c, k, excl_start, excl_other, buf)
        f = buf[:2 * n].copy()
        db = x[bonds[:, 1]] - x[bonds[:, 0]]
        db[:, :2] = _min_image(db[:, :2], box)
        length = np.linalg.norm(db, axis=1)
        lam = length / a
        fb = 2.0 * G_T0 * area_b / a * (lam**3 - lam**-3)
        fv = (fb / length)[:, None] * db
        np.add.at(f, bonds[:, 0], fv)
        np.add.at(f, bonds[:, 1], -fv)
        return f + f_ext

    def inter_min(x):
        d = x[:n, None] - x[None, n:]
        d[..., :2] = _min_image(d[..., :2], box)
        return math.sqrt((d**2).sum(-1).min())

    mass = 1.0
    k_max = 8 * 2 * k + 36 * G_T0 * area_b / a**2
    dt = 0.3 / math.sqrt(k_max / mass)
    h = r_min_ratio * d_c
    dh = 1e-4 * d_c
    k_n = k * (sheet_contact_load(h - dh, AREA_PP, d_c) - sheet_contact_load(h + dh, AREA_PP, d_c)) / (2 * dh)
    c = 2.0 * zeta * math.sqrt(mass * k_n)
    f = forces(x)
    d_ever = inter_min(x)
    for step in range(steps):
        v += 0.5 * dt * (f - c * v) / mass
        x += dt * v
        f = forces(x)
        v += 0.5 * dt * (f - c * v) / mass
        if step % 5 == 0:
            d_ever = min(d_ever, inter_min(x))
    gap = x[n:, 2].mean() - x[:n, 2].mean()
    d = _min_image(x[n:, None, :2] - x[None, :n, :2], box)
    rho = np.sqrt((d**2).sum(-1)).min(axis=1)
    return dict(gap=gap / d_c, d_final=inter_min(x) / d_c, d_ever=d_ever / d_c, rho=rho / a,
                residual=np.abs(f).max() / load)


@pytest.mark.parametrize("r_min_ratio,seed", [(0.5, 0), (0.6, 1)])
def test_pressed_sheets_hold_design_gap(r_min_ratio, seed):
    """Static design (eq. SC2): the sheets slide into the weakest (hollow) registration and settle
    exactly at the design plane gap; no inter-sheet particle distance ever below 0.5 d_c."""
    out = _press_sheets(r_min_ratio, zeta=0.5, seed=seed)
    assert out["residual"] < 1e-6  # converged
    np.testing.assert_allclose(out["rho"], 1.0 / math.sqrt(3.0), rtol=1e-4)  # hollow registration
    assert out["gap"] >= r_min_ratio * (1 - 1e-3)
    assert out["gap"] <= r_min_ratio * (1 + 1e-3)  # not over-designed either: the worst case is met
    assert out["d_final"] >= r_min_ratio
    assert out["d_ever"] >= 0.5


def test_pressed_sheets_undamped_step_load_at_r_min_07():
    """Dynamic margin: at r_min_ratio = 0.7 even an undamped step load of P_T0 does not push the
    sheets through each other (at 0.5 a damping ratio ≤ 0.1 does, see the report)."""
    out = _press_sheets(0.7, zeta=0.0, seed=3)
    assert out["d_ever"] >= 0.5
    assert out["gap"] > 0.5


def test_neighbour_loop_equals_reference_loop(squashed):
    """The engine's pass (wall-wall pairs from the cell list, physics/interactions.pair_forces)
    gives the same self-contact forces as the brute-force reference, bitwise per particle up to
    summation order, and adds them to the contact stiffness of the time-step limit."""
    from cellshrink.physics.coupling import ContactLaw
    from cellshrink.physics.fluid import FluidLaw
    from cellshrink.physics.interactions import PairForces, PressureTerms, pair_forces
    from cellshrink.physics.neighbours import build_neighbour_list, neighbour_list

    x, n_fluid, n_wall, start, other = squashed
    d_c, k = A_REST, K_TEST
    x = x.copy()
    x[:n_fluid] += 100.0  # fluid far away: only self-contact acts
    n = x.shape[0]
    is_wall = np.zeros(n, np.uint8)
    is_wall[n_fluid:] = 1
    nl_start, nl = build_neighbour_list(x, is_wall, 1e-9, 1e-9, 1.05 * d_c)[:2]
    acc, fc, kc, fself = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(n), np.zeros((n_wall, 3))
    zeros = np.zeros(n_fluid)
    pair_forces(x, np.zeros((n, 3)), np.ones(n), n_fluid, neighbour_list(nl_start, nl, n_fluid),
                FluidLaw(1e-9, 0, 0.0, 1e-9, 0.0, False), PressureTerms(zeros, np.ones(n_fluid), zeros),
                ContactLaw(1e-9, 1.5e-9, 0.0, 0.0), SelfContactLaw(d_c, k, start, other), PairForces(acc, fc, kc, fself))
    ref = _forces(x, n_fluid, n_wall, d_c, k, start, other)
    np.testing.assert_allclose(fself, ref, rtol=0, atol=1e-13 * np.abs(ref).max())
    assert np.abs(ref).max() > 0 and np.all(fc == 0.0) and np.all(acc == 0.0)
    assert np.all(kc[n_fluid:][np.abs(ref).sum(axis=1) > 0] > 0)  # stiffness for Δt
    assert np.all(kc[n_fluid:] <= 2 * k * 18)  # each pair adds at most 2k (eq. SC1)
