"""A fluid under tension holding a compressed, unbuckled wall (docs/verification.md, check 11.3).

Long runs, selected with ``pytest -m physics``. The wall is made thick and soft (G = 1.2 MPa,
T0 = 3 µm, rest radius 49.7 µm) so that its buckling pressure 4√(κY)/R_r² = 20 kPa is more than
twice the tension at λ ≈ 0.99 (P(0.99) ≈ −9 kPa), and the wall–fluid attraction is at its
largest allowed ratio (0.2: it can pass 17.6 kPa of tension, theory.contact_tension_capacity).
The moisture 0.252 of this cell puts its wall at λ ≈ 0.989 (measured).

The run uses the corrected continuity without the Shepard re-normalisation: with Shepard the
re-normalised density hides a cavity's missing neighbours, and this fluid opens a cavity at
about −1.4 kPa instead of pulling the wall in (measured; docs/model.md §11). Checks: the wall
load on the wall law at the mean bond stretch within 2 % of |P|, the interior pressure within
5 % of the wall load, and no particle pairs (smallest pair distance ≥ 0.5 Δ). The same cell
without the artificial pressure (eq. F8) pairs its particles up and loses the tension. With the
ambient pressure (eq. A1) and Shepard, the same moisture puts the wall at λ ≈ 0.983 (0.77 p_c);
at the specified λ ≈ 0.99 (moisture 0.263) every figure holds with half a buckling pressure of
ambient and the contact designed for it (D14); with the contact designed for P_T0 there the wall
law holds but the spread and the pair figure miss (docs/model.md D13). Without F8 that cell holds
too: its gauge pressure is in tension, its absolute pressure P + p_a is not.

The cells are laid out as compressed spheres (``drying.below_rest = "quench"``): the check is of a
fluid holding a given compressed sphere. By the slow route (the default below rest) the same
moisture lays the fluid out in the descended wall at its water volume plus the empty layer
(``drying.descent_layer``), and this thick wall ends less compressed (measured in CI, 2026-12-24:
λ 0.9988 at moisture 0.252, 0.995 with the ambient), outside the λ these checks are designed at.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest

from cellshrink import theory
from cellshrink.engine import run_state
from cellshrink.params import ModelParams

pytestmark = pytest.mark.physics

NOMINAL = 0.252


def _params(negative_pressure: str, **numerics) -> ModelParams:
    numerics = {"negative_pressure": negative_pressure, "density_correction": "none",
                "background_pressure_ratio": 0.0} | numerics
    return ModelParams.for_food(
        "apple", cell={"wall_thickness_m": 3e-6, "wall_shear_modulus_pa": 1.2e6},
        wall={"imperfection": 0.0}, contact={"attraction_ratio": 0.2}, numerics=numerics,
        drying={"below_rest": "quench"})


def _pair_and_wall_distances(result, params) -> tuple[np.ndarray, np.ndarray]:
    """Per fluid particle, over the fluid spacing Δ: the distance to its nearest other fluid
    particle and to the nearest wall particle (brute force in blocks)."""
    nf = result.stats["n_fluid"]
    pos, wall = result.final.positions[:nf], result.final.positions[nf:]
    spacing = result.stats["h_m"] / params.resolution.smoothing_eta
    d, dw = np.empty(len(pos)), np.empty(len(pos))
    for a in range(0, len(pos), 1000):
        block = np.linalg.norm(pos[a:a + 1000, None, :] - pos[None, :, :], axis=2)
        block[np.arange(len(block)), np.arange(a, a + len(block))] = np.inf
        d[a:a + 1000] = block.min(axis=1)
        dw[a:a + 1000] = np.linalg.norm(pos[a:a + 1000, None, :] - wall[None, :, :], axis=2).min(axis=1)
    return d / spacing, dw / spacing


def _smallest_pair_over_spacing(result, params) -> tuple[float, float]:
    d = _pair_and_wall_distances(result, params)[0]
    return float(d.min()), float(np.percentile(d, 1))


@pytest.fixture(scope="module", autouse=True)
def _threads():
    numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))


@pytest.fixture(scope="module")
def with_remedy():
    params = _params("artificial")
    return params, run_state(params, NOMINAL)


@pytest.fixture(scope="module")
def with_ambient():
    """The default numerics (Shepard, artificial pressure) with an ambient pressure of one buckling
    pressure, 20 kPa (docs/model.md D13): the fluid's absolute pressure stays positive."""
    params = _params("artificial", density_correction="shepard", background_pressure_ratio=1.0)
    return params, run_state(params, NOMINAL)


def _at_the_specified_stretch(remedy: str):
    """The §11.3 geometry, λ ≈ 0.99 (moisture 0.263), with half a buckling pressure of ambient and
    the wall-fluid contact designed for that ambient (contact.design_pressure = "ambient", D14)."""
    params = _params(remedy, density_correction="shepard", background_pressure_ratio=0.5)
    params = params.replace(contact={"design_pressure": "ambient"})
    return params, run_state(params, 0.263)


@pytest.fixture(scope="module")
def at_the_specified_stretch():
    return _at_the_specified_stretch("artificial")


@pytest.fixture(scope="module")
def at_the_specified_stretch_without_f8():
    """The same cell without the artificial pressure: the ambient alone keeps the fluid's absolute
    pressure positive (P + p_a ≈ +2 kPa), so it has no tension to be unstable under."""
    return _at_the_specified_stretch("none")


@pytest.fixture(scope="module")
def without_remedy():
    params = _params("none")
    return params, run_state(params, NOMINAL, max_steps=12000)


def test_compressed_unbuckled_cell_holds_the_wall_law_under_tension(with_remedy):
    params, r = with_remedy
    m = r.metrics
    d, c = params.derived, params.cell
    assert r.converged, r.stats
    lam = m["stretch_bond_mean"]
    assert 0.985 < lam < 0.995  # compressed, near λ = 0.99
    p = theory.wall_pressure(lam, c.wall_shear_modulus_pa, c.wall_thickness_m, d.rest_radius)
    assert p < -5e3
    p_c = 4.0 * math.sqrt(d.bending_rigidity * 4.0 * c.wall_shear_modulus_pa * c.wall_thickness_m) / d.rest_radius**2
    assert p_c >= 2.0 * abs(p)  # unbuckled by design
    assert m["sphericity"] > 0.999
    assert m["turgor_pa"] == pytest.approx(p, rel=0.02)
    assert m["pressure_interior_pa"] == pytest.approx(m["turgor_pa"], rel=0.05)
    assert _smallest_pair_over_spacing(r, params)[0] >= 0.5


def test_without_the_remedy_the_fluid_pairs_up_and_loses_the_tension(with_remedy, without_remedy):
    params, r = without_remedy
    smallest, first_percentile = _smallest_pair_over_spacing(r, params)
    assert first_percentile < 0.3  # particles collapse onto each other (the tensile instability)
    assert abs(r.metrics["turgor_pa"]) < 0.5 * abs(with_remedy[1].metrics["turgor_pa"])


def test_with_an_ambient_pressure_the_fluid_holds_the_wall_law_and_stays_uniform(with_ambient):
    """Measured: P̄ = −15.59 kPa on the wall law (0.07 %), interior rel. std 3.2 % (the §10.4 figure, missed
    without the ambient), sphericity 0.9993, the smallest fluid pair 0.75 Δ. The fluid fills the cell closer
    to the wall (the contact pushes), so the same moisture compresses the wall more (λ 0.983 against
    0.989) and the load is 0.77 p_c: still unbuckled. The artificial pressure (F8) acts on the gauge
    pressure, so the layer pressed on the wall does not pair up (with F8 on the absolute pressure it
    did not engage and 0.4 % of that layer came closer than 0.5 Δ, smallest 0.45 Δ; docs/model.md D13)."""
    params, r = with_ambient
    m = r.metrics
    d, c = params.derived, params.cell
    assert r.converged, r.stats
    assert d.background_pressure == pytest.approx(d.buckling_pressure) and d.buckling_pressure > 19e3
    lam = m["stretch_bond_mean"]
    assert 0.975 < lam < 0.99
    p = theory.wall_pressure(lam, c.wall_shear_modulus_pa, c.wall_thickness_m, d.rest_radius)
    assert -0.9 * d.buckling_pressure < p < -5e3
    assert m["sphericity"] > 0.999  # unbuckled
    assert m["turgor_pa"] == pytest.approx(p, rel=0.02)
    assert m["pressure_interior_std"] < 0.05  # §10.4
    assert m["pressure_interior_pa"] == pytest.approx(m["turgor_pa"], rel=0.05)
    d, dw = _pair_and_wall_distances(r, params)
    assert d.min() >= 0.5  # §11.3, the layer on the wall included
    assert d[dw > 1.5].min() >= 0.7


def _holds_the_wall_law_at_the_specified_stretch(params, r) -> float:
    """The checks both runs at λ ≈ 0.99 meet: converged, a compressed sphere, the wall load on the
    wall law at the bond stretch within 2 %, the interior within 5 % of it and uniform (§10.4);
    returns the wall law's pressure."""
    m = r.metrics
    d, c = params.derived, params.cell
    assert r.converged, r.stats
    lam = m["stretch_bond_mean"]
    assert 0.985 < lam < 0.995  # λ ≈ 0.99
    p = theory.wall_pressure(lam, c.wall_shear_modulus_pa, c.wall_thickness_m, d.rest_radius)
    assert p < -5e3
    assert m["sphericity"] > 0.999
    assert m["turgor_pa"] == pytest.approx(p, rel=0.02)
    assert m["pressure_interior_std"] < 0.05  # §10.4
    assert m["pressure_interior_pa"] == pytest.approx(m["turgor_pa"], rel=0.05)
    return p


def test_at_the_specified_stretch_every_tension_figure_holds(at_the_specified_stretch):
    """Measured (2026-12-22): λ_bond 0.991, P̄ −7.83 kPa against −7.84 kPa on the wall law (0.15 %,
    0.39 p_c), interior −8.16 kPa (4.2 %), interior rel. std 2.7 %, sphericity 0.9997, smallest fluid
    pair 0.85 Δ (bulk 0.92 Δ), 10 598 steps. With the contact designed for P_T0 instead, the same
    cell missed the spread (4.85 % at this ambient, 6.5 % at p_a = p_c) and the pair figure (0.47 Δ
    in the layer on the wall): docs/model.md D13, D14."""
    params, r = at_the_specified_stretch
    m = r.metrics
    d = params.derived
    assert d.background_pressure == pytest.approx(0.5 * d.buckling_pressure)
    p = _holds_the_wall_law_at_the_specified_stretch(params, r)
    assert d.buckling_pressure >= 2.0 * abs(p)  # compressed, unbuckled by design
    pairs, _ = _pair_and_wall_distances(r, params)
    assert pairs.min() >= 0.5  # §11.3, the layer on the wall included
    assert m["fluid_pair_min"] == pytest.approx(pairs.min(), rel=1e-9) and m["fluid_paired"] == 0.0


def test_at_the_specified_stretch_the_ambient_alone_holds_the_tension(at_the_specified_stretch_without_f8):
    """Measured (2026-12-22), the run of the test above without F8: λ_bond 0.991, P̄ −7.93 kPa against
    −7.94 kPa on the wall law (0.15 %), interior −7.76 kPa (2.2 %), rel. std 1.1 %, sphericity 0.9997,
    smallest fluid pair 0.61 Δ (bulk 0.86 Δ), 12 010 steps. The gauge pressure is in tension, the
    absolute one is not: the remedy that carries the check here is the ambient (D13)."""
    params, r = at_the_specified_stretch_without_f8
    m = r.metrics
    p = _holds_the_wall_law_at_the_specified_stretch(params, r)
    assert p + params.derived.background_pressure > 0.0  # gauge tension, absolute compression
    assert m["fluid_pair_min"] >= 0.5 and m["fluid_paired"] == 0.0
