"""The slow route below the wall's rest size (docs/model.md §12.1; cellshrink.engine.descent):

* which states descend (``drying.below_rest``), and what their resolved start says;
* the bump of the stress-free shape: where it is, how deep and wide;
* a wall thinner than ``drying.descent_gamma`` descends with κ raised to that γ and ends on its own κ;
* a wall held at its rest volume stays a sphere (§12: no faceting at the five-fold vertices);
* the fluid laid out in a mirror-buckled wall is inside it, off it by the layout gap, and holds
  the target mass;
* a descended state's wall is held while its fluid settles, then released with the contact of its
  ambient;
* a descended state's checkpoint resumes from its particles, bit for bit, without descending again.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest

from cellshrink.engine import new_state, restore_state, rhs
from cellshrink.engine import step as engine_step
from cellshrink.engine.callbacks import density_hooks, fluid_outside
from cellshrink.engine.descent import VolumeControl, bare_wall, descent_bending_factor
from cellshrink.engine.layout import (fluid_inside_wall, lay_out_in_wall, rest_vertices, wall_mesh,
                                     without_isolated_points)
from cellshrink.engine.targets import resolve_state
from cellshrink.geometry import icosahedron_face_centre, icosphere_bond_length_stats
from cellshrink.params import ModelParams
from cellshrink.physics.integrate import nearest_wall_distance
from cellshrink.theory import mirror_buckling_depth


@pytest.fixture(autouse=True)
def one_thread():
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(before)


def _params(level=3, **sections):
    return ModelParams.for_food("apple", resolution={"wall_subdivisions": level}, **sections)


def test_which_states_descend():
    quench, slow = _params(drying={"below_rest": "quench"}), _params()
    assert resolve_state(quench, 0.1).start == "estimate"  # the quench layout, when asked for
    t = resolve_state(slow, 0.1)
    assert (t.start, t.layout_pressure) == ("descent", 0.0) and math.isnan(t.layout_radius) and t.compressed
    for nominal in (1.0, 0.5, 0.2):  # above rest: unchanged
        assert resolve_state(slow, nominal) == resolve_state(quench, nominal)
    chain = _params(drying={"below_rest": "descent", "start": "path_below_rest"})
    assert resolve_state(chain, 0.1).start == "previous"  # the drying path, when asked for


def test_bump_of_the_stress_free_shape():
    p = _params(level=4, wall={"bump_depth": 2.0, "bump_width": 1.5})
    mesh, unit = wall_mesh(p, 1.0, bumped=True)
    r_r, t0 = p.derived.rest_radius, p.cell.wall_thickness_m
    rest = rest_vertices(p, unit, r_r, bumped=True)
    sink = r_r - np.linalg.norm(rest, axis=1)
    a = icosahedron_face_centre()
    deepest = int(np.argmax(sink))
    width = 1.5 * icosphere_bond_length_stats(4)[2]  # radians on the unit sphere
    theta = np.arccos(np.clip(unit @ a, -1, 1))
    assert theta[deepest] == pytest.approx(theta.min(), rel=1e-9)  # at (one of) the vertices nearest the centre
    assert np.allclose(sink, 2.0 * t0 * np.exp(-(theta / width) ** 2), atol=1e-12 * r_r)
    # the rest geometry is the bumped one: the wall laid out there carries no stretch
    plain, _ = wall_mesh(p, 1.0)
    assert not np.allclose(mesh.l0, plain.l0) and np.allclose(
        mesh.l0, np.linalg.norm(rest[mesh.bonds[:, 1]] - rest[mesh.bonds[:, 0]], axis=1), rtol=1e-14)
    assert np.array_equal(wall_mesh(_params(level=4, wall={"bump_depth": 0.0}), 1.0, bumped=True)[0].l0, plain.l0)


def test_thin_wall_descends_with_kappa_raised_to_the_descent_gamma():
    """γ = Y R_r²/κ = 12 (R_r/T0)² for κ = G T0³/3 (§12): the apple wall's 1.25·10⁶ is lowered to
    drying.descent_gamma = 3·10⁴ by κ × γ/3·10⁴; a wall already thicker, or descent_gamma 0, keeps κ."""
    p = _params(level=3)
    r_r, t0 = p.derived.rest_radius, p.cell.wall_thickness_m
    gamma = 12.0 * (r_r / t0) ** 2
    assert gamma == pytest.approx(1.25e6, rel=0.01)
    assert descent_bending_factor(p, r_r) == pytest.approx(gamma / 3e4, rel=1e-9)
    assert descent_bending_factor(_params(level=3, drying={"descent_gamma": 0.0}), r_r) == 1.0
    thick = _params(level=3, wall={"bending_rigidity_j": 100.0 * p.derived.bending_rigidity})
    assert descent_bending_factor(thick, r_r) == 1.0


def test_release_ends_on_the_walls_own_bending():
    """The raised κ is lowered in geometric steps, V* held, and the wall ends with its own hinges."""
    p = _params(level=2)
    mesh, unit = wall_mesh(p, 1.0, bumped=True)
    r_r = p.derived.rest_radius
    own, s = bare_wall(p, mesh, rest_vertices(p, unit, r_r, True), r_r)
    vc = VolumeControl(own.with_bending(40.0), s, 1e-2, 0.1)
    assert vc.w.kappa == pytest.approx(40.0 * own.kappa) and np.allclose(vc.w.bend[1], 40.0 * own.bend[1])
    seen = []
    vc.set_wall = (lambda f: (lambda w: (seen.append(w.kappa / own.kappa), f(w))))(vc.set_wall)
    v_star = vc.v_target
    vc.release_bending(own, 40.0, 0.4, stages=4)
    assert seen == pytest.approx([40.0 ** 0.75, 40.0 ** 0.5, 40.0 ** 0.25, 1.0])
    assert vc.w is own and vc.v_target == v_star


def test_wall_held_at_its_rest_volume_stays_a_sphere():
    """The stress-free sphere held at V* = V_rest, kicked with random velocities of 10⁻³ bond per
    breathing period: ten periods later it is the sphere again, to 2·10⁻⁷ R_r (the rest lengths and
    angles are the sphere's, so no five-fold vertex facets; a flat rest angle would)."""
    p = _params(level=3, wall={"bump_depth": 0.0})
    mesh, unit = wall_mesh(p, 1.0)
    r_r = p.derived.rest_radius
    vc = VolumeControl(*bare_wall(p, mesh, rest_vertices(p, unit, r_r, False), r_r), 1e-3, 0.1)
    bond = float(mesh.l0.mean())
    vc.s.v[:] = 1e-3 * bond / vc.period * np.random.default_rng(1).standard_normal(vc.s.v.shape)
    vc.hold(0.25)
    kicked = float(np.max(np.abs(np.linalg.norm(vc.s.x - vc.s.x.mean(axis=0), axis=1) - r_r)))
    vc.hold(10.0)
    r = np.linalg.norm(vc.s.x - vc.s.x.mean(axis=0), axis=1)  # about its centre: the kick's momentum moved it
    assert kicked > 1e-6 * r_r  # the kick moved it
    assert np.max(np.abs(r - r_r)) < 2e-7 * r_r


def _mirror_buckled(unit, radius, d=0.3, axis=(0.0, 0.0, 1.0)):
    a = np.asarray(axis) / np.linalg.norm(axis)
    x = unit * radius
    z = x @ a
    cap = z > (1.0 - d) * radius
    x[cap] += (2.0 * ((1.0 - d) * radius - z[cap]))[:, None] * a
    return x


def test_fluid_laid_out_in_a_mirror_buckled_wall():
    p = _params(level=4)
    t = resolve_state(_params(level=4, drying={"below_rest": "descent"}), 0.1)
    mesh, unit = wall_mesh(p, 1.0, bumped=True)
    wall = _mirror_buckled(unit, t.rest_radius, mirror_buckling_depth(1.0 - t.stretch**3))
    lay = lay_out_in_wall(p, mesh, wall, t.mass, t.spacing)
    nf = lay.n_fluid
    assert lay.m[:nf].sum() == pytest.approx(t.mass, rel=0.05)
    dist = np.empty(nf)
    nearest_wall_distance(lay.x, nf, dist)
    assert dist.min() >= p.resolution.layout_gap * lay.spacing * (1 - 1e-12)
    from cellshrink.physics.containment import points_inside_mesh, surface_offsets
    assert points_inside_mesh(lay.x[:nf], wall, mesh.triangles).all()
    # the lattice does not follow the inverted cap: points there are moved off the triangles' planes
    surface = np.linalg.norm(surface_offsets(lay.x[:nf], wall, mesh.triangles), axis=1)
    gap = p.resolution.layout_gap * lay.spacing
    assert surface.min() >= 0.499 * gap
    assert np.array_equal(lay.x[nf:], wall) and np.all(lay.rho[nf:] == 0.0)
    # with resolution.layout_min_neighbours = 5 (the carrot preset) the same lattice at the same spacing
    # loses exactly the points that, pass by pass, have fewer than 5 others within 1.5 Δ (brute force)
    every = fluid_inside_wall(p, wall, mesh.triangles, lay.spacing)
    pruned = fluid_inside_wall(p.replace(resolution={"layout_min_neighbours": 5}), wall, mesh.triangles, lay.spacing)
    left = every
    while True:
        others = np.concatenate([(np.linalg.norm(left[a:a + 500, None] - left[None], axis=2) <= 1.5 * lay.spacing)
                                 .sum(axis=1) - 1 for a in range(0, left.shape[0], 500)])
        if others.min() >= 5:
            break
        left = left[others >= 5]
    assert 0 < pruned.shape[0] < every.shape[0] and np.array_equal(pruned, left)


def test_isolated_points_dropped_until_none_is_left():
    """A cubic block (spacing 1), a line of five points leaving its corner along x at spacing 1, and
    a lone point. Within 1.5 the line's inner points have 2 others and its free end 1, the point
    next to the block 4 (one face, two edge neighbours of the block and the line's next point), the
    block's corner 6. With least = 2 the line goes point by point from its free end -- each pass
    leaves a new end with 1 -- down to the point next to the block, the lone point at once; with
    least = 5 the whole line goes in one pass and the block stays whole."""
    block = np.stack(np.meshgrid(*[np.arange(4.0)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    line = np.array([[3.0 + k, 0.0, 0.0] for k in range(1, 6)])
    lone = np.array([[20.0, 20.0, 20.0]])
    pts = np.concatenate([block, line, lone])
    assert np.array_equal(without_isolated_points(pts, 1.5, 2), np.concatenate([block, line[:1]]))
    assert np.array_equal(without_isolated_points(pts, 1.5, 5), block)
    assert np.array_equal(without_isolated_points(pts, 1.5, 0), pts)
    assert without_isolated_points(lone, 1.5, 1).shape[0] == 0


def test_descended_wall_held_while_the_fluid_settles():
    """The wall stands still for drying.descent_settle breathing periods T_b = 2π R_r √(σ/(12 G T0))
    after the fluid is laid out (σ the wall's mass per area), the fluid moving; then it is released,
    and the contact designed for the ambient (contact.descent_design)."""
    p = _params(level=2, drying={"below_rest": "descent", "descent_rate": 0.02, "descent_hold": 2.0,
                                 "descent_release": 2.0, "descent_settle": 0.1, "descent_soften": 0.0,
                                 "descent_settle_contact": 1.0})
    s = new_state(p, 0.1)
    c, nf = p.cell, s.n_fluid
    sigma = p.derived.wall_mass_total / s.mesh.area0.sum()
    t_b = 2 * math.pi * s.targets.rest_radius * math.sqrt(sigma / (12 * c.wall_shear_modulus_pa * c.wall_thickness_m))
    assert s.wall_held_until == pytest.approx(0.1 * t_b, rel=1e-12)
    wall0, fluid0 = s.x[nf:].copy(), s.x[:nf].copy()
    hooks = density_hooks(s)
    held = 0
    while s.t + s.dt <= s.wall_held_until:
        engine_step(s, hooks)
        held += 1
    assert held >= 10
    np.testing.assert_array_equal(s.x[nf:], wall0)
    assert not s.v[nf:].any()
    assert np.abs(s.x[:nf] - fluid0).max() > 0.0
    held_contact = s.contact
    engine_step(s, hooks)  # the step that releases it
    released_contact = s.contact
    for _ in range(5):
        engine_step(s, hooks)
    assert np.abs(s.x[nf:] - wall0).max() > 0.0 and s.v[nf:].any()  # released
    # released, the contact is designed for the ambient p_a its fluid holds (eq. C3 is linear in D_rep)
    p_a, p_t0 = p.derived.background_pressure, p.cell.turgor_fresh_pa
    assert s.targets.contact_design == p_t0 and s.targets.released_contact_design == p_a
    assert released_contact.d_rep / held_contact.d_rep == pytest.approx(p_a / p_t0, rel=0.02)
    t, s.t = s.t, 0.0  # the same geometry, held and released
    rhs.set_contact(s)
    as_held = s.contact
    s.t = t
    rhs.set_contact(s)
    assert s.contact.d_rep / as_held.d_rep == pytest.approx(p_a / p_t0, rel=1e-12) and s.contact.r0 == as_held.r0
    assert released_contact.d_att == pytest.approx(0.1 * released_contact.d_rep, rel=1e-12)
    same = _params(level=2, contact={"descent_design": "as"}, drying={"below_rest": "descent"})
    assert resolve_state(same, 0.1).released_contact_design == p_t0
    raised = resolve_state(_params(level=2, drying={"below_rest": "descent"}), 0.1)  # the default: 5
    assert (raised.contact_design, raised.released_contact_design) == (5.0 * p_t0, p_a)
    above = _params(level=2, drying={"below_rest": "descent", "descent_settle_contact": 5.0})
    assert resolve_state(above, 0.5).contact_design == p_t0  # only a descended state's held wall


def test_held_contact_softened_to_the_released_one_before_the_release():
    """With drying.descent_soften, the held wall's contact design falls geometrically from the held
    design (settle_contact × P_T0) to the released one (p_a) over the last descent_soften T_b of the
    hold, set every step, the wall still held; D_rep follows it (eq. C3 is linear in D_rep)."""
    p = _params(level=2, drying={"below_rest": "descent", "descent_rate": 0.02, "descent_hold": 2.0,
                                 "descent_release": 2.0, "descent_settle": 0.2, "descent_soften": 0.1,
                                 "descent_settle_contact": 5.0})
    s = new_state(p, 0.1)
    held, released = s.targets.contact_design, s.targets.released_contact_design
    assert (held, released) == (5.0 * p.cell.turgor_fresh_pa, p.derived.background_pressure)
    end = s.wall_held_until
    assert rhs.softening_from(s) == pytest.approx(0.5 * end, rel=1e-12)
    t = s.t
    for frac, want in ((0.25, held), (0.5, held), (0.75, held * (released / held) ** 0.5),
                       (0.9, held * (released / held) ** 0.8), (1.0, released)):
        s.t = frac * end
        assert rhs.contact_design_now(s) == pytest.approx(want, rel=1e-12), frac
    s.t = t
    nf, wall0 = s.n_fluid, s.x[s.n_fluid:].copy()
    hooks = density_hooks(s)
    seen = []
    while s.t + s.dt <= end:
        engine_step(s, hooks)
        if s.t > 0.5 * end:
            seen.append((s.t, s.contact.d_rep))
    np.testing.assert_array_equal(s.x[nf:], wall0)  # held all along
    assert len(seen) >= 5
    d_rep = np.array([d for _, d in seen])
    assert np.all(np.diff(d_rep) < 0.0)  # lowered at every step of the window
    geo = s.targets.contact_design
    s.t, first = seen[0][0], s.contact  # same geometry: the design alone sets D_rep's ratio
    rhs.set_contact(s)
    at_first = s.contact.d_rep
    s.t = seen[-1][0]
    rhs.set_contact(s)
    ratio = (released / geo) ** ((seen[-1][0] - seen[0][0]) / (0.5 * end))
    assert s.contact.d_rep / at_first == pytest.approx(ratio, rel=1e-9)
    assert first.r0 == s.contact.r0


def test_descended_state_resumes_without_descending_again():
    # the wall is released between the checkpoint (step 30) and the end (step 50)
    p = _params(level=2, drying={"below_rest": "descent", "descent_rate": 0.02, "descent_hold": 2.0,
                                 "descent_release": 2.0, "descent_settle": 0.18})
    s = new_state(p, 0.1)
    assert s.targets.start == "descent" and not fluid_outside(s).size
    for _ in range(30):
        engine_step(s, density_hooks(s))
    data = s.checkpoint()
    r = restore_state(p, data)
    assert r.targets.start == "descent" and r.t < r.wall_held_until == s.wall_held_until
    np.testing.assert_array_equal(r.mesh.l0, s.mesh.l0)  # the bumped rest geometry
    for _ in range(20):
        engine_step(s, density_hooks(s))
        engine_step(r, density_hooks(r))
    assert s.t > s.wall_held_until
    np.testing.assert_array_equal(r.x, s.x)
    np.testing.assert_array_equal(r.v, s.v)
