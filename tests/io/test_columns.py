"""The registry of metrics.csv's columns (cellshrink/io/columns.py) drives the CSV, the figure's
panels and the documented table docs/columns.md, which stays current."""

from __future__ import annotations

from pathlib import Path

from cellshrink.io import columns
from cellshrink.io.results import INT_COLUMNS, METRIC_COLUMNS, NORMALISED, TEXT_COLUMNS
from cellshrink.plot.panels import DEFAULT_SPEC, METRIC_LOOK, UNIT_RATIOS

ROOT = Path(__file__).resolve().parents[2]

# the header of metrics.csv: a change here changes every table written (and the fingerprint)
CSV_HEADER = (
    "state_index,state_nominal,x_over_x0,converged,status,steps,sim_time_s,wall_time_s,fluid_mass_kg,turgor_pa,"
    "turgor_window_pa,turgor_target_pa,pressure_interior_pa,volume_m3,surface_area_m2,section_area_m2,"
    "section_perimeter_m,diameter_eq_m,section_diameter_eq_m,feret_m,sphericity,roundness,section_circularity,"
    "section_roundness_imagej,section_aspect_ratio,section_major_m,section_minor_m,section_compactness,"
    "section_solidity,section_loops,section_holes,dimples,inversion_depth_m,inverted_share,dimple_depth_over_law,"
    "volume_loss,rim_folds,rim_radius_m,outer_radius_m,wall_off_fluid,fluid_pair_min,fluid_paired,area_surface_norm,"
    "area_section_norm,diameter_norm,perimeter_norm,n_fluid,n_wall,particle_steps_per_s,dt_s,dt_limiter"
)


def test_docs_columns_md_is_generated_from_the_registry():
    path = ROOT / columns.DOC_PATH
    assert path.is_file() and path.read_text(encoding="utf-8") == columns.columns_markdown(), (
        f"{columns.DOC_PATH} is not the registry's table: run `{columns.DOC_COMMAND}`")


def test_the_csv_columns_are_the_registry_in_order():
    assert ",".join(name for name, _ in METRIC_COLUMNS) == CSV_HEADER
    assert METRIC_COLUMNS == tuple((c.name, c.source) for c in columns.COLUMNS)
    assert INT_COLUMNS == ("state_index", "steps", "section_loops", "section_holes", "dimples", "rim_folds",
                           "n_fluid", "n_wall")
    assert TEXT_COLUMNS == ("status", "dt_limiter")
    assert list(NORMALISED.items()) == [("area_surface_norm", "surface_area_m2"),
                                        ("area_section_norm", "section_area_m2"),
                                        ("diameter_norm", "diameter_eq_m"), ("perimeter_norm", "section_perimeter_m")]


def test_every_column_has_a_unit_and_a_definition():
    suffix_unit = {"_m3": "m³", "_m2": "m²", "_m": "m", "_pa": "Pa", "_kg": "kg", "_s": "s"}
    for c in columns.COLUMNS:
        assert c.source in ("result", "stats", "metrics", "derived") and c.kind in ("float", "int", "text", "bool")
        assert c.unit and len(c.definition) > 10 and "|" not in c.definition and "\n" not in c.definition, c.name
        for suffix, unit in suffix_unit.items():
            if c.name.endswith(suffix) and not c.name.endswith("_per_s"):
                assert c.unit == unit, (c.name, c.unit)
                break
        assert (c.of is not None) == c.name.endswith("_norm"), c.name
        assert c.of is None or columns.column(c.of).source == "metrics"


def test_the_panels_come_from_the_registry():
    assert DEFAULT_SPEC == "area_section_norm+area_surface_norm,diameter_norm,perimeter_norm,turgor_pa"
    assert METRIC_LOOK["turgor_pa"] == ("turgor pressure", "turgor (kPa)", 1e-3, None)
    assert METRIC_LOOK["area_section_norm"] == ("section area", r"area ratio $A/A_0$ (–)", 1.0, 2.0 / 3.0)
    assert set(METRIC_LOOK) <= set(columns.names()) and UNIT_RATIOS <= set(METRIC_LOOK)
    assert all(columns.column(m).source in ("metrics", "derived") for m in METRIC_LOOK)
