"""The cell state is declared where it is made: every field in ``CellState.__slots__``, set by the
constructor, none added later by the modules that step it; the options are resolved into numbers
once; a checkpoint holds the same keys as before the fields were grouped."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from cellshrink.engine import density_hooks, new_state, restore_state
from cellshrink.engine import step as engine_step
from cellshrink.engine.state import CellState
from cellshrink.params import ModelParams

SMALL = {"wall_subdivisions": 3}

# the keys of a checkpoint as finished run folders hold them (their names must not change)
CHECKPOINT_KEYS = {
    "x", "v", "m", "rho", "acc", "drho", "fcontact", "kcontact", "fbond", "fself", "kt_wall", "normals", "l0", "area0",
    "x_ref", "limiter_counts", "turgor_filtered", "t", "step_count", "dt", "h", "r0", "rc", "d_rep", "d_att", "skin",
    "turgor", "turgor_abs", "volume", "wall_area", "mass_delivered", "mass_initial", "rebuilds", "pair_evaluations",
    "v_max", "a_max", "v_rms", "kinetic_energy", "bending_energy", "limiter", "nominal", "start"}


@pytest.fixture(scope="module", autouse=True)
def one_thread():
    old = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(old)


def _stepped(steps: int = 3, **sections) -> CellState:
    params = ModelParams.for_food("apple", resolution=SMALL, **sections)
    s = new_state(params, 1.0)
    hooks = density_hooks(s)
    for _ in range(steps):
        engine_step(s, hooks)
    return s


def _declared(s: CellState) -> set[str]:
    """The fields that hold a value (a slot never set raises AttributeError on reading)."""
    return {name for name in CellState.__slots__ if hasattr(s, name)}


@pytest.mark.parametrize("sections", [{}, {"wall": {"dashpot": "explicit"}}])
def test_every_field_is_declared_and_set_by_the_constructor(sections):
    s = _stepped(**sections)
    assert not hasattr(s, "__dict__")  # no field can be added outside the class
    assert _declared(s) == set(CellState.__slots__)
    with pytest.raises(AttributeError):
        s.undeclared_field = 1.0


def test_options_are_resolved_once():
    s = _stepped(1, wall={"dashpot": "explicit"}, numerics={"negative_pressure": "clamp"})
    n = s.numerics
    assert not n.implicit_dashpot and n.gamma_explicit == s.params.derived.wall_damping > 0.0
    assert s.dashpot_work is None
    assert n.pressure.clamp and n.pressure.tensile_eps == 0.0
    assert isinstance(n.kernel, int) and isinstance(n.corrected, bool)
    implicit = _stepped(1)
    assert implicit.numerics.implicit_dashpot and implicit.numerics.gamma_explicit == 0.0
    assert implicit.dashpot_work is not None
    with pytest.raises(AttributeError):
        implicit.numerics.kernel = 1  # frozen for the run


def test_checkpoint_keys_and_homes():
    s = _stepped()
    data = s.checkpoint()
    assert set(data) == CHECKPOINT_KEYS
    assert data["r0"][()] == s.contact.r0 and data["d_att"][()] == s.contact.d_att
    assert data["skin"][()] == s.neighbours.skin
    assert np.array_equal(data["x_ref"], s.neighbours.x_ref) and np.array_equal(data["l0"], s.mesh.l0)
    back = restore_state(s.params, data)
    assert back.contact == s.contact and back.neighbours.skin == s.neighbours.skin
    assert all(np.array_equal(back.checkpoint()[k], v) for k, v in data.items())
