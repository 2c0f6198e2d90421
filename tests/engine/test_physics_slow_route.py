"""Apple and grape at X/X0 = 0.1, carrot at 0.2, by the default route below rest, the slow route
(docs/model.md §13). Carrot at 0.1 is not among them: by the route it holds its fluid and converges
but ends in 3 dimples (docs/validation.md).

Long runs, selected with ``pytest -m physics`` (about ten minutes each on one core): the state is
laid out by its wall's descent, filled with the fluid, held while the fluid settles, released and
run to steady. Checked against thin-shell theory for a slowly deflated, volume-controlled shell
(specification §12): one dimple; its depth on the isometric mirror-buckling law
ΔV/V_r = (3/2)(d/R_r)² − (1/2)(d/R_r)³ within 10 % at the volume the cell ends at (the law from
:func:`cellshrink.theory.mirror_buckling_depth`, the depth measured from the outer sphere); the
inverted area share on the reflected cap's; a suction no larger than the wall's buckling pressure
p_c; the fluid inside and on the wall (containment is checked by the run itself at its end).
"""

from __future__ import annotations

import math

import numba
import pytest

from cellshrink import theory
from cellshrink.engine import run_state
from cellshrink.params import ModelParams

pytestmark = pytest.mark.physics


@pytest.fixture(scope="module", autouse=True)
def _threads():
    numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))


@pytest.fixture(scope="module", params=(("apple", 0.1), ("grape", 0.1), ("carrot", 0.2)),
                ids=lambda c: f"{c[0]}-{c[1]}")
def dried(request):
    food, nominal = request.param
    params = ModelParams.for_food(food)
    assert params.drying.below_rest == "descent"  # the default route
    return food, params, run_state(params, nominal)


def test_converges_from_its_descent(dried):
    name, _, r = dried
    assert r.converged, (name, r.stats)
    assert r.stats["start"] == "descent" and r.stats["layout_time_s"] > 0.0


def test_one_dimple_on_the_isometric_law(dried):
    """The depth of the deepest inversion against the sphere through the outer wall is 2d for a
    reflected cap of height d (model.md §13); the law's d follows from the volume the cell lost."""
    name, _, r = dried
    m = r.metrics
    assert m["dimples"] == 1, (name, m["dimples"])
    loss = m["volume_loss"]
    assert 0.1 < loss < 0.5
    d_law = theory.mirror_buckling_depth(loss)  # in units of R_r
    measured = m["inversion_depth_m"] / m["outer_radius_m"]
    assert measured == pytest.approx(2.0 * d_law, rel=0.10), (name, measured, 2.0 * d_law)
    assert m["dimple_depth_over_law"] == pytest.approx(1.0, abs=0.10)
    # the reflected cap's share of the sphere's area is its height over the diameter, d/2
    assert m["inverted_share"] == pytest.approx(d_law / 2.0, rel=0.15), (name, m["inverted_share"], d_law / 2.0)


def test_suction_within_the_buckling_pressure(dried):
    name, params, r = dried
    p_c = params.derived.buckling_pressure
    turgor = r.metrics["turgor_window_pa"]
    assert -p_c <= turgor < 0.0, (name, turgor, p_c)
    assert math.isfinite(r.metrics["pressure_interior_pa"])


def test_fluid_on_the_wall(dried):
    _, _, r = dried
    assert r.metrics["wall_off_fluid"] <= 0.01
