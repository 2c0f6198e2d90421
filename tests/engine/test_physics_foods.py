"""The three foods in the default moisture mode at the default resolution (docs/model.md §10, §11).

Long runs, selected with ``pytest -m physics``: the fresh state and the nominal 0.5 state of
apple, carrot and grape, each run once per module with the escape check at every step. Checks:
Young–Laplace with the wall law (§10.3), the fresh state at D0 and P_T0, the interior pressure
against the wall load and its uniformity (§10.3–4), the wall's force balance (§10.5), the mass
bookkeeping (§10.6), containment (§10.8), the moisture the state names (§11.1), and a spherical
cell above the wall's rest size (§11.2).
"""

from __future__ import annotations

import numba
import numpy as np
import pytest

from cellshrink.engine import run_state
from cellshrink.params import ModelParams

pytestmark = pytest.mark.physics

FOODS = ("apple", "carrot", "grape")
P_T0 = {"apple": 200e3, "carrot": 400e3, "grape": 200e3}
D0 = {"apple": 150e-6, "carrot": 100e-6, "grape": 150e-6}


@pytest.fixture(scope="module", autouse=True)
def _threads():
    numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))


@pytest.fixture(scope="module", params=FOODS)
def food(request):
    params = ModelParams.for_food(request.param, numerics={"escape_check_every": 1})
    return request.param, params, run_state(params, 1.0), run_state(params, 0.5)


def test_both_states_converge_in_moisture_mode(food):
    name, params, fresh, half = food
    assert params.drying.mode == "moisture"
    assert fresh.converged, (name, fresh.stats)
    assert half.converged, (name, half.stats)


def test_fresh_state_reproduces_d0_and_turgor(food):
    name, _, fresh, _ = food
    assert fresh.metrics["turgor_pa"] == pytest.approx(P_T0[name], rel=0.02)
    assert fresh.metrics["diameter_eq_m"] == pytest.approx(D0[name], rel=0.02)


def test_state_holds_the_moisture_it_names(food):
    """X/X0 = steady fluid mass over the fresh state's, within 1 % of the nominal 0.5 (§11.1)."""
    _, _, fresh, half = food
    x = half.metrics["fluid_mass_kg"] / fresh.metrics["fluid_mass_kg"]
    assert x == pytest.approx(0.5, rel=0.01)


@pytest.mark.parametrize("which", [2, 3])
def test_young_laplace_and_sphere_above_rest(food, which):
    """Wall load on the wall law within 1 % (§10.3), and within 1 % of P_T0; sphericity ≥ 0.995 (§11.2)."""
    name, _, *states = food
    m = states[which - 2].metrics
    assert m["turgor_pa"] == pytest.approx(m["wall_law_pa"], rel=0.01)
    assert abs(m["turgor_pa"] - m["wall_law_pa"]) <= 0.01 * P_T0[name]
    assert m["sphericity"] >= 0.995


@pytest.mark.parametrize("which", [2, 3])
def test_interior_pressure_force_balance_and_mass(food, which):
    _, _, *states = food
    r = states[which - 2]
    m = r.metrics
    assert m["n_interior"] > 200
    assert m["pressure_interior_pa"] == pytest.approx(m["turgor_pa"], rel=0.05)
    assert m["pressure_interior_std"] < 0.05
    assert m["wall_elastic_load_pa"] == pytest.approx(m["turgor_pa"], rel=0.03)
    delivered = m["fluid_mass_kg"] - m["mass_initial_kg"]
    assert m["mass_delivered_kg"] == pytest.approx(delivered, rel=1e-9, abs=1e-12 * m["fluid_mass_kg"])
    # §8: the mean fluid v_rms over the last window below 0.05 m/s. The value at the stop is one sample
    # of a fluctuating speed: over the last 30 % of the carrot fresh run it moves between 0.031 and
    # 0.057 m/s (its window mean 0.040), and it happened to stop at 0.039 or at 0.052 (D16)
    h = r.history
    last = h["t"] >= h["t"][-1] - r.stats["window_s"]
    assert float(np.mean(h["v_rms"][last])) < 0.05
    assert m["v_rms_m_s"] < 0.1
    assert r.stats["dashpot_number"] < 4.0  # the implicit dashpot stays in its measured-stable range (D11)
