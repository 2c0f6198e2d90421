"""Fast engine checks of the integrator on a small apple cell (wall_subdivisions = 3: 642 wall + 685 fluid particles).

* total momentum Σ m v is conserved by the forces and the kick–drift–kick integrator;
* mass bookkeeping: mass_delivered = Σ m_fluid − mass_initial;
* no fluid particle leaves the wall;
* checkpoint / restore continues bitwise identically (also through an .npz file);
* the result does not depend on the numba thread count;
* invalid parameters raise ValueError naming ``section.key`` before any work.

The module runs numba with one thread: on the shared 2-core test machine the OpenMP workers of
the parallel kernels spin against other jobs and a step costs ~25 ms instead of ~2.5 ms. The loops
gather per particle without reductions, so the numbers do not depend on the thread count
(checked by :func:`test_thread_count_does_not_change_results`).
"""

from __future__ import annotations

import math
import re

import numba
import numpy as np
import pytest

from cellshrink.engine import density_hooks, integrator, new_state, restore_state, run_state
from cellshrink.engine import step as engine_step
from cellshrink.engine.callbacks import fluid_outside
from cellshrink.engine.rhs import evaluate
from cellshrink.engine.timestep import set_dt
from cellshrink.params import ModelParams
from cellshrink.physics.transfer import fluid_mass

SMALL = {"wall_subdivisions": 3}


def step(s):
    """One step as run_state takes it (with the Shepard re-initialisation)."""
    engine_step(s, density_hooks(s))


@pytest.fixture(autouse=True, scope="module")
def _one_numba_thread():
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(before)


def _params(**sections):
    res = dict(SMALL, **sections.pop("resolution", {}))
    return ModelParams.for_food("apple", resolution=res, **sections)


def _momentum(sim):
    return (sim.m[:, None] * sim.v).sum(axis=0)


def _kicked_sim(acceleration, amplitude=0.02, seed=0):
    """Undamped cell with a random velocity field on every particle (fluid and wall)."""
    p = _params(wall={"damping_n_s_m": 0.0}, drying={"transfer_acceleration": acceleration})
    sim = new_state(p, 1.0)
    rng = np.random.default_rng(seed)
    sim.v += rng.normal(0.0, amplitude, sim.v.shape)
    evaluate(sim)
    set_dt(sim)
    return sim


def _track_transfer_momentum(monkeypatch):
    """Wrap the integrator's transfer step to accumulate the momentum change of the mass scaling
    (m_i ← factor·m_i at fixed v_i: the water leaving carries its momentum)."""
    acc = np.zeros(3)
    original = integrator.transfer

    def wrapped(s, dt):
        before = _momentum(s)
        original(s, dt)
        acc[:] += _momentum(s) - before

    monkeypatch.setattr(integrator, "transfer", wrapped)
    return acc


def test_momentum_conserved_with_transfer_nearly_off(monkeypatch):
    sim = _kicked_sim(1e-9)
    dp_transfer = _track_transfer_momentum(monkeypatch)
    p0 = _momentum(sim)
    scale = float(np.sum(sim.m * np.linalg.norm(sim.v, axis=1)))
    worst_raw = 0.0
    worst_forces = 0.0
    for _ in range(1000):
        step(sim)
        p = _momentum(sim)
        worst_raw = max(worst_raw, float(np.abs(p - p0).max()) / scale)
        worst_forces = max(worst_forces, float(np.abs(p - p0 - dp_transfer).max()) / scale)
    assert sim.finite and sim.v_rms > 0.0
    # forces + integrator: round-off only (measured ~1e-14)
    assert worst_forces <= 1e-12, worst_forces
    # raw Σ m v: with a = 1e-9 the mass scaling still moves it by (ΔM/M)·p_fluid ≈ 7e-12 · p_fluid
    # (measured ≈ 4.5e-12 of Σ m|v|), so 1e-12 is not reachable here; bound at 1e-10
    assert worst_raw <= 1e-10, worst_raw


def test_momentum_conserved_with_transfer_off():
    sim = _kicked_sim(1e-15)
    p0 = _momentum(sim)
    scale = float(np.sum(sim.m * np.linalg.norm(sim.v, axis=1)))
    worst = 0.0
    for _ in range(1000):
        step(sim)
        worst = max(worst, float(np.abs(_momentum(sim) - p0).max()) / scale)
    assert worst <= 1e-12, worst


def test_mass_bookkeeping():
    # turgor mode: the fresh layout's mass is adjusted until the wall holds P_T0
    sim = new_state(_params(drying={"mode": "turgor"}), 1.0)
    m_initial = fluid_mass(sim.m, sim.n_fluid)
    assert sim.mass_initial == m_initial
    for _ in range(500):
        step(sim)
    now = fluid_mass(sim.m, sim.n_fluid)
    assert abs(sim.mass_delivered) > 1e-3 * m_initial  # the transfer really moved mass
    assert abs(sim.mass_delivered - (now - sim.mass_initial)) <= 1e-10 * m_initial
    # wall masses are untouched by the transfer
    assert np.all(sim.m[sim.n_fluid:] == sim.m[sim.n_fluid])


def test_no_fluid_escapes():
    sim = new_state(_params(), 1.0)
    for k in range(300):
        step(sim)
        out = fluid_outside(sim)
        assert out.size == 0, f"step {k + 1}: {out.size} fluid particle(s) outside, first {out[:5]}"


FIELDS = ("x", "v", "rho", "m")


def _assert_same_state(a, b):
    for name in FIELDS:
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.t == b.t and a.dt == b.dt
    assert a.step_count == b.step_count
    assert a.mass_delivered == b.mass_delivered
    assert a.rebuilds == b.rebuilds


def test_checkpoint_restore_is_bitwise(tmp_path):
    params = _params()
    sim = new_state(params, 1.0)
    for _ in range(200):
        step(sim)
    data = sim.checkpoint()
    np.savez(tmp_path / "ckpt.npz", **data)
    for _ in range(300):
        step(sim)
    restored = restore_state(params, data)
    for _ in range(300):
        step(restored)
    _assert_same_state(sim, restored)
    with np.load(tmp_path / "ckpt.npz") as loaded:
        from_file = restore_state(params, loaded)
    for _ in range(300):
        step(from_file)
    _assert_same_state(sim, from_file)


def test_thread_count_does_not_change_results():
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("numba has a single thread")
    params = _params()
    runs = []
    for threads in (1, 2):
        numba.set_num_threads(threads)
        try:
            sim = new_state(params, 1.0)
            for _ in range(60):
                step(sim)
        finally:
            numba.set_num_threads(1)
        runs.append(sim)
    _assert_same_state(*runs)


# ----------------------------------------------------------------------------- validation
def _wall_spacing():
    return _params().derived.wall_bond_mean


BAD = [
    ("cell.wall_shear_modulus_pa", {"cell": {"wall_shear_modulus_pa": -1.0}}),
    ("cell.diameter_m", {"cell": {"diameter_m": 0.0}}),
    ("cell.diameter_m", {"cell": {"diameter_m": float("nan")}}),
    ("cell.turgor_fresh_pa", {"cell": {"turgor_fresh_pa": float("nan")}}),
    ("cell.wall_thickness_m", {"cell": {"wall_thickness_m": float("inf")}}),
    ("fluid.viscosity_pa_s", {"fluid": {"viscosity_pa_s": float("nan")}}),
    ("fluid.modulus_pa", {"fluid": {"modulus_pa": -20e6}}),
    ("wall.damping_n_s_m", {"wall": {"damping_n_s_m": float("nan")}}),
    ("resolution.fluid_spacing_m", {"resolution": {"fluid_spacing_m": float("nan")}}),
    ("drying.transfer_acceleration", {"drying": {"transfer_acceleration": float("nan")}}),
    ("numerics.cfl_acoustic", {"numerics": {"cfl_acoustic": float("nan")}}),
]

# wall spacing ≥ fluid spacing: the message names a resolution key (it reads "raise
# resolution.wall_subdivisions or the fluid spacing")
RESOLUTION_KEY = r"resolution\.(wall_subdivisions|fluid_spacing_m|fluid_spacing_factor)"


def _bad_spacing_cases():
    w = _wall_spacing()
    return [
        {"resolution": {"fluid_spacing_m": 1e-7}},
        {"resolution": {"fluid_spacing_m": 0.9 * w}},
        {"resolution": {"fluid_spacing_m": w}},  # equal is already invalid (≥)
        {"resolution": {"fluid_spacing_factor": 0.9}},
    ]


def _build(overrides):
    sections = {k: dict(v) for k, v in overrides.items()}
    cell = sections.pop("cell", {})
    res = dict(SMALL, **sections.pop("resolution", {}))
    return ModelParams.for_food("apple", cell=cell, resolution=res, **sections)


@pytest.fixture
def no_work(monkeypatch):
    """Any attempt to build a cell fails the test: errors must come before any work."""

    def forbidden(*args, **kwargs):
        raise AssertionError("run_state started building the cell before validating")

    monkeypatch.setattr("cellshrink.engine.loop.new_state", forbidden)
    monkeypatch.setattr("cellshrink.engine.loop.restore_state", forbidden)


@pytest.mark.parametrize("key,overrides", BAD, ids=[f"{k}-{i}" for i, (k, _) in enumerate(BAD)])
def test_validate_names_the_parameter(key, overrides, no_work):
    params = _build(overrides)
    with pytest.raises(ValueError, match=re.escape(key)):
        params.validate()
    with pytest.raises(ValueError, match=re.escape(key)):
        run_state(params, 1.0, max_steps=1)


@pytest.mark.parametrize("case", range(4))
def test_wall_spacing_must_be_below_fluid_spacing(case, no_work):
    params = _build(_bad_spacing_cases()[case])
    assert params.derived.wall_bond_mean >= params.derived.spacing
    with pytest.raises(ValueError, match=RESOLUTION_KEY):
        params.validate()
    with pytest.raises(ValueError, match=RESOLUTION_KEY):
        run_state(params, 1.0, max_steps=1)


def test_valid_parameters_pass():
    p = _params()
    assert p.validate() is p
    # a fluid spacing just above the wall spacing passes the resolution check
    d = p.derived
    ok = _build({"resolution": {"fluid_spacing_m": 1.1 * d.wall_bond_max}})
    assert ok.validate() is ok
    assert math.isfinite(ok.derived.h)


def test_drying_path_start_takes_the_previous_particles():
    """drying.start = previous: the state starts from the particles of the state before it, keeps
    their positions, and the transfer law then takes the fluid mass towards the new target."""
    p = _params(drying={"mode": "moisture", "start": "previous"})
    first = new_state(p, 1.0)
    for _ in range(50):
        step(first)
    with pytest.raises(ValueError, match="previous"):
        new_state(p, 0.8)
    nxt = new_state(p, 0.8, previous=first.particles())
    assert nxt.targets.start == "previous"
    assert np.array_equal(nxt.x, first.x) and np.array_equal(nxt.m, first.m)
    assert nxt.mass_initial == fluid_mass(first.m, first.n_fluid)
    m0 = fluid_mass(nxt.m, nxt.n_fluid)
    for _ in range(100):
        step(nxt)
    m1 = fluid_mass(nxt.m, nxt.n_fluid)
    assert m1 < m0 and m1 > nxt.targets.mass  # drying towards 0.8 of the fresh mass
    restored = restore_state(p, nxt.checkpoint())
    assert restored.targets.start == "previous" and np.array_equal(restored.x, nxt.x)
    other = _params(drying={"mode": "moisture", "start": "previous"}, resolution={"wall_subdivisions": 2})
    with pytest.raises(ValueError, match="wall particles of this resolution"):
        new_state(other, 0.8, previous=first.particles())


def test_drying_path_from_an_estimate_start_keeps_its_fluid_count():
    """A drying-path state after a state started from its own estimate (drying.start =
    "path_below_rest") takes that state's particles, although their fluid count is not the fresh
    layout's; restored from a checkpoint it is the same state."""
    p = _params(drying={"mode": "moisture", "start": "estimate"})
    before = new_state(p, 0.6)
    for _ in range(20):
        step(before)
    fresh_count = new_state(p, 1.0).n_fluid
    assert before.n_fluid != fresh_count
    nxt = new_state(p, 0.5, start="previous", previous=before.particles())
    assert nxt.n_fluid == before.n_fluid and nxt.n_wall == before.n_wall
    assert np.array_equal(nxt.x, before.x) and np.array_equal(nxt.v, before.v)
    assert np.array_equal(nxt.rho, before.rho) and nxt.mass_initial == fluid_mass(before.m, before.n_fluid)
    for _ in range(30):
        step(nxt)
    restored = restore_state(p, nxt.checkpoint())
    assert restored.targets.start == "previous"
    step(nxt)
    step(restored)
    for name in ("x", "v", "rho", "m"):
        assert np.array_equal(getattr(restored, name), getattr(nxt, name))


def test_compressed_estimate_gets_the_seeded_imperfection():
    """The quench layout (drying.below_rest = quench): a compressed sphere with a seeded radial noise."""
    p = _params(drying={"mode": "moisture", "below_rest": "quench"})
    a, b = new_state(p, 0.1), new_state(p, 0.1)
    r = np.linalg.norm(a.x[a.n_fluid:], axis=1)
    assert np.array_equal(a.x, b.x)  # reproducible from numerics.seed
    assert r.std() == pytest.approx(p.wall.imperfection * a.mesh.l0.mean(), rel=0.1)
    other = new_state(_params(drying={"mode": "moisture", "below_rest": "quench"}, numerics={"seed": 3}), 0.1)
    assert not np.array_equal(other.x[a.n_fluid:], a.x[a.n_fluid:])
    above_rest = new_state(p, 0.5)
    r = np.linalg.norm(above_rest.x[above_rest.n_fluid:], axis=1)
    assert r.std() < 1e-12 * r.mean()  # a stretched sphere is laid out perfect
    # the imperfection belongs to the point of the sphere, not to the wall numbering (D16): the k-th
    # number of its stream goes to the icosphere's vertex k
    from cellshrink.engine.layout import wall_mesh

    mesh, _ = wall_mesh(p, a.targets.contraction)
    k = np.random.default_rng([p.numerics.seed, 1]).standard_normal(a.n_wall)
    r = np.linalg.norm(a.x[a.n_fluid:], axis=1)
    np.testing.assert_allclose(r - r.mean(), (k[mesh.icosphere_index] - k.mean()) * p.wall.imperfection
                               * mesh.l0.mean(), rtol=0, atol=1e-9 * r.mean())


def test_shepard_above_rest_leaves_out_the_buckled_states():
    """numerics.density_correction = "shepard_above_rest": a state above the wall's rest size takes
    the numbers of "shepard" bit for bit, a buckled one (its estimate a compressed sphere) those of
    "none"."""
    from cellshrink.engine.callbacks import shepard_applies
    from cellshrink.engine.targets import resolve_state

    quench = {"below_rest": "quench"}  # the buckled state's start is not what is checked: the cheaper layout
    mixed = _params(numerics={"density_correction": "shepard_above_rest"}, drying=quench)
    assert not resolve_state(mixed, 0.5).compressed and resolve_state(mixed, 0.1).compressed
    assert resolve_state(mixed, 0.5).shepard and not resolve_state(mixed, 0.1).shepard
    for nominal, like in ((0.5, "shepard"), (0.1, "none")):
        a = new_state(mixed, nominal)
        b = new_state(_params(numerics={"density_correction": like}, drying=quench), nominal)
        assert shepard_applies(a) == (like == "shepard")
        for _ in range(45):  # past two re-normalisations (every 20 steps)
            step(a)
            step(b)
        for name in ("x", "v", "rho"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), (nominal, name)
