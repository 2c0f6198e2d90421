"""Config resolution: broken configs → one-line ConfigError naming file and key; precedence; round trip."""

from __future__ import annotations

import dataclasses
import math
import os
import tomllib
from pathlib import Path

import pytest

from cellshrink.config import DEFAULT_STATES, ConfigError, OutputOptions, config_hash, resolve_config, resolved_toml
from cellshrink.params import ModelParams

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
BASE = 'food = "apple"\n[resolution]\nwall_subdivisions = 2\n'


def write(tmp_path: Path, text: str, name: str = "case.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# (id, file text, --set overrides, substrings the message must contain)
BROKEN = [
    ("malformed", 'food = "apple"\n[cell\n', [], ["invalid TOML"]),
    ("unknown-key", BASE + "[cell]\ndiametr_m = 1e-4\n", [], ["cell.diametr_m", "did you mean cell.diameter_m"]),
    ("unknown-section", BASE + "[cel]\ndiameter_m = 1e-4\n", [], ["cel", "did you mean cell"]),
    ("start-in-sweep", BASE + "[sweep]\nstart = 'fresh'\n", [], ["sweep.start", "drying.start"]),
    ("wrong-type", BASE + "[cell]\ndiameter_m = 'big'\n", [], ["cell.diameter_m", "expected a number"]),
    ("int-for-int", BASE.replace("= 2", "= 2.5"), [], ["resolution.wall_subdivisions", "integer"]),
    ("negative", BASE + "[fluid]\nviscosity_pa_s = -0.1\n", [], ["fluid.viscosity_pa_s", "> 0", "allowed"]),
    ("zero", BASE + "[cell]\nturgor_fresh_pa = 0\n", [], ["cell.turgor_fresh_pa", "> 0"]),
    ("nan", BASE + "[fluid]\nmodulus_pa = nan\n", [], ["fluid.modulus_pa", "finite"]),
    ("inf", BASE + "[cell]\nwall_thickness_m = inf\n", [], ["cell.wall_thickness_m", "finite"]),
    ("bad-choice", BASE + "[drying]\nmode = 'fast'\n", [], ["drying.mode", "turgor", "moisture"]),
    ("state-above-1", BASE + "[sweep]\nstates = [1.0, 1.2]\n", [], ["sweep.states", "1.2", "(0, 1]"]),
    ("state-zero", BASE + "[sweep]\nstates = [1.0, 0.0]\n", [], ["sweep.states", "(0, 1]"]),
    ("state-negative", BASE + "[sweep]\nstates = [1.0, -0.5]\n", [], ["sweep.states"]),
    ("missing-fresh", BASE + "[sweep]\nstates = [0.9, 0.5]\n", [], ["sweep.states", "1.0"]),
    ("duplicate", BASE + "[sweep]\nstates = [1.0, 0.5, 0.5]\n", [], ["sweep.states", "twice"]),
    ("same-folder", BASE + "[sweep]\nstates = [1.0, 0.501, 0.504]\n", [], ["sweep.states", "x0.50"]),
    ("states-not-list", BASE + "[sweep]\nstates = 0.5\n", [], ["sweep.states"]),
    ("unknown-food", 'food = "banana"\n', [], ["food", "banana", "apple, carrot, grape"]),
    ("no-food", "[resolution]\nwall_subdivisions = 2\n", [], ["food", "missing"]),
    ("output-negative", BASE + "[output]\ndump_every = -5\n", [], ["output.dump_every", ">= 0"]),
    ("output-threads", BASE + "[output]\nthreads_per_worker = 0\n", [], ["output.threads_per_worker"]),
    ("set-no-equals", BASE, ["cell.diameter_m"], ["--set", "section.key=value"]),
    ("set-bad-value", BASE, ["cell.diameter_m=1e-"], ["--set", "cell.diameter_m", "cannot parse"]),
    ("set-unknown-key", BASE, ["steady.max_step=10"], ["--set", "steady.max_step", "did you mean steady.max_steps"]),
    ("set-unknown-section", BASE, ["stedy.max_steps=10"], ["--set", "stedy", "did you mean steady"]),
    ("set-bad-range", BASE, ["contact.standoff=2"], ["contact.standoff", "< 1"]),
    ("set-wrong-type", BASE, ["steady.max_steps=ten"], ["steady.max_steps", "integer"]),
]


@pytest.mark.parametrize("text, overrides, expected", [c[1:] for c in BROKEN], ids=[c[0] for c in BROKEN])
def test_broken_config_raises_one_line_error(tmp_path, text, overrides, expected):
    path = write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        resolve_config(path, overrides)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(str(path))
    for part in expected:
        assert part in message, message


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="not found") as info:
        resolve_config(tmp_path / "nope.toml")
    assert "nope.toml" in str(info.value)


@pytest.mark.skipif(os.geteuid() == 0, reason="root can read any file")
def test_unreadable_file(tmp_path):
    path = write(tmp_path, BASE)
    path.chmod(0)
    with pytest.raises(ConfigError, match="cannot read"):
        resolve_config(path)


def test_directory_instead_of_file(tmp_path):
    with pytest.raises(ConfigError, match="directory"):
        resolve_config(tmp_path)


def test_precedence_preset_file_set(tmp_path):
    path = write(tmp_path, 'food = "carrot"\n[cell]\nturgor_fresh_pa = 350e3\n[resolution]\nwall_subdivisions = 2\n'
                           "[steady]\nmax_steps = 1000\n")
    rc = resolve_config(path, ["steady.max_steps=77", "drying.start=fresh", 'numerics.kernel="cubic_spline"'])
    carrot = ModelParams.for_food("carrot")
    assert rc.food == "carrot"
    assert rc.params.cell.diameter_m == carrot.cell.diameter_m  # preset
    assert rc.params.cell.turgor_fresh_pa == 350e3  # file beats preset
    assert rc.params.steady.max_steps == 77  # --set beats file
    assert rc.params.drying.start == "fresh"  # bare word taken as a string
    assert rc.params.numerics.kernel == "cubic_spline"
    assert rc.states == (1.0, 0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1)  # default sweep
    assert rc.output.dump_every == 0 and rc.output.checkpoint_every_s == 300.0 and rc.output.threads_per_worker == 1


def test_set_food_and_states(tmp_path):
    rc = resolve_config(write(tmp_path, BASE), ["food=grape", "sweep.states=[1.0, 0.3]", "output.dump_every=10"])
    assert rc.food == "grape" and rc.params.cell.wall_thickness_m == 62e-9
    assert rc.states == (1.0, 0.3) and rc.output.dump_every == 10


def test_states_keep_given_order_and_ints_become_floats(tmp_path):
    rc = resolve_config(write(tmp_path, BASE + "[sweep]\nstates = [0.5, 1, 0.25]\n"))
    assert rc.states == (0.5, 1.0, 0.25)
    assert all(isinstance(x, float) for x in rc.states)


def test_integer_for_float_key_is_canonical(tmp_path):
    a = resolve_config(write(tmp_path, BASE + "[cell]\nturgor_fresh_pa = 200000\n", "a.toml"))
    b = resolve_config(write(tmp_path, BASE + "[cell]\nturgor_fresh_pa = 200000.0\n", "b.toml"))
    assert isinstance(a.params.cell.turgor_fresh_pa, float)
    assert config_hash(a, 0.5) == config_hash(b, 0.5)


def test_resolved_toml_round_trip(tmp_path):
    rc = resolve_config(write(tmp_path, BASE + "[sweep]\nstates = [1.0, 0.55]\n[output]\ndump_every = 20\n"),
                        ["wall.permeability_m_pa_s=3e-6", "steady.max_steps=500"])
    text = resolved_toml(rc)
    resolved = write(tmp_path, text, "config.resolved.toml")
    data = tomllib.loads(text)
    for section in ModelParams.SECTIONS:  # every key written
        assert set(data[section]) == set(rc.params.to_dict()[section])
    again = resolve_config(resolved)
    assert again.params == rc.params
    assert again.states == rc.states and again.output == rc.output
    assert config_hash(again, 0.55) == config_hash(rc, 0.55)


def test_config_hash_depends_on_physics_and_nominal_only(tmp_path):
    path = write(tmp_path, BASE)
    base = resolve_config(path)
    assert config_hash(base, 1.0) != config_hash(base, 0.5)
    assert config_hash(base, 1.0) != config_hash(resolve_config(path, ["fluid.viscosity_pa_s=0.2"]), 1.0)
    assert config_hash(base, 1.0) == config_hash(resolve_config(path, ["output.dump_every=5"]), 1.0)


def test_config_hash_covers_the_particle_numbering(tmp_path, monkeypatch):
    import cellshrink.config as config

    base = resolve_config(write(tmp_path, BASE))
    before = config_hash(base, 1.0)
    monkeypatch.setattr(config, "PARTICLE_NUMBERING", "fluid-morton/wall-icosphere")
    assert config_hash(base, 1.0) != before  # particles saved in another numbering do not hold


@pytest.mark.parametrize("food", ["apple", "carrot", "grape", "smoke"])
def test_shipped_configs_resolve(food):
    rc = resolve_config(CONFIGS / f"{food}.toml")
    assert 1.0 in rc.states
    if food != "smoke":
        preset = ModelParams.for_food(food)
        assert rc.params.cell == preset.cell
        assert rc.params.resolution.wall_subdivisions == 4
        assert rc.states == (1.0, 0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1)


@pytest.mark.parametrize("food", ["apple", "carrot", "grape"])
def test_food_configs_run_the_verified_defaults(food):
    """The food configs run the engine defaults that docs/model.md §11 verified: every value is
    their food's default (`cellshrink validate --resolved` shows them)."""
    rc = resolve_config(CONFIGS / f"{food}.toml")
    assert rc.params == ModelParams.for_food(food)
    assert rc.states == DEFAULT_STATES and rc.output == OutputOptions()


@pytest.mark.parametrize("name", ["apple", "carrot", "grape", "smoke"])
def test_shipped_configs_say_only_what_differs_from_their_food(name):
    """A shipped config resolves to its food's defaults plus exactly what it says, and says nothing
    its food already gives (a repeated default would be a second declaration of it)."""
    path = CONFIGS / f"{name}.toml"
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    said = {section: values for section, values in data.items() if isinstance(values, dict)}
    food = ModelParams.for_food(data["food"])
    rc = resolve_config(path)
    assert rc.params == food.replace(**{s: v for s, v in said.items() if s in ModelParams.SECTIONS})
    assert rc.states == tuple(said.get("sweep", {}).get("states", DEFAULT_STATES))
    assert rc.output == OutputOptions(**said.get("output", {}))
    defaults = {**food.to_dict(), "sweep": {"states": list(DEFAULT_STATES)}, "output": dataclasses.asdict(OutputOptions())}
    repeated = [f"{s}.{k}" for s, values in said.items() for k, v in values.items() if defaults[s][k] == v]
    assert not repeated, f"configs/{name}.toml repeats defaults: {repeated}"


@pytest.mark.parametrize("food,n", [("apple", 2), ("apple", 3), ("apple", 4), ("apple", 5), ("carrot", 4),
                                    ("grape", 4)])
def test_wall_damping_ratio(food, n):
    """γ = ζ √(4√3 G T0 m_w) (D11): the same damping ratio for every food and level; the published
    5e-6 N s/m for the apple wall at n = 4; an absolute damping_n_s_m replaces it."""
    p = ModelParams.for_food(food, resolution={"wall_subdivisions": n})
    c, d = p.cell, p.derived
    m_w = d.wall_mass_total / d.n_wall
    gamma = p.wall.damping_ratio * math.sqrt(4 * math.sqrt(3) * c.wall_shear_modulus_pa * c.wall_thickness_m * m_w)
    assert d.wall_damping == pytest.approx(gamma, rel=1e-14)
    if (food, n) == ("apple", 4):
        assert d.wall_damping == pytest.approx(5e-6, rel=1e-3)
    assert p.replace(wall={"damping_n_s_m": 2e-6}).derived.wall_damping == 2e-6
    assert p.replace(wall={"damping_ratio": 0.0}).derived.wall_damping == 0.0


def test_fluid_spacing_follows_the_wall_up_to_fluid_subdivisions():
    """Δ = 1.15 × mean wall bond of level min(wall_subdivisions, fluid_subdivisions) (§3): a level-5
    wall keeps the level-4 fluid by default; raising fluid_subdivisions refines the fluid with it."""
    from cellshrink.geometry.mesh import icosphere_bond_length_stats

    radius = 75e-6
    spacing = {n: ModelParams.for_food("apple", resolution={"wall_subdivisions": n}).derived.spacing for n in (3, 4, 5, 6)}
    for n in (3, 4):
        assert spacing[n] == pytest.approx(1.15 * icosphere_bond_length_stats(n)[2] * radius, rel=1e-12)
    assert spacing[5] == spacing[4] and spacing[6] == spacing[4]
    fine = ModelParams.for_food("apple", resolution={"wall_subdivisions": 5, "fluid_subdivisions": 5}).derived
    assert fine.spacing == pytest.approx(1.15 * icosphere_bond_length_stats(5)[2] * radius, rel=1e-12)
    assert fine.spacing < 0.51 * spacing[4]  # the level-5 bond is about half the level-4 one
    # an explicit spacing still wins over both levels
    assert ModelParams.for_food("apple", resolution={"wall_subdivisions": 5, "fluid_spacing_m": 5e-6}).derived.spacing == 5e-6
