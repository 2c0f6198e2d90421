"""Run configuration: the TOML schema, its defaults, validation and ``--set`` overrides.

A config file names a food preset (top-level ``food``), may override any key of the
:class:`~cellshrink.params.ModelParams` sections, and adds ``[sweep]`` (the dryness states) and
``[output]`` (dump/checkpoint/thread options). Values are resolved in the order
*preset → file → --set*. Every problem becomes a :class:`ConfigError` whose message is one line,
``<file>: <section.key>: <problem>; allowed: ...``.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import json
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import theory
from .declare import check_value, declared_fields, describe_allowed, type_name
from .foods import food_names
from .params import ModelParams
from .sections import DEFAULT_STATES, OutputOptions, SweepOptions

SECTIONS = ModelParams.SECTIONS


class ConfigError(ValueError):
    """A config problem; ``str(err)`` is the one line shown to the user."""


@dataclass(frozen=True)
class RunConfig:
    """A fully resolved run: model parameters, the sweep states, output options, where it came from."""

    food: str  # the preset the cell values started from
    params: ModelParams
    states: tuple[float, ...]
    output: OutputOptions = field(default_factory=OutputOptions)
    source: Path | None = None
    overrides: tuple[str, ...] = ()

    def to_toml_dict(self) -> dict[str, Any]:
        """Every key of the resolved config, ready for ``tomli_w.dumps``."""
        out: dict[str, Any] = {"food": self.food}
        out.update(self.params.to_dict())
        out["sweep"] = {"states": [float(s) for s in self.states]}
        out["output"] = dataclasses.asdict(self.output)
        return out


# ----------------------------------------------------------------------------- schema helpers
SECTION_TYPES: dict[str, type] = {name: ModelParams.__dataclass_fields__[name].default_factory for name in SECTIONS}
SECTION_TYPES["sweep"] = SweepOptions
SECTION_TYPES["output"] = OutputOptions

# section -> key -> field (its declaration: default, unit, doc, allowed values); every key of a config
FIELDS: dict[str, dict[str, dataclasses.Field]] = {name: declared_fields(spec) for name, spec in SECTION_TYPES.items()}

# section -> key -> TOML type name: 'str', 'int', 'float', 'bool', 'list' (sweep.states, held as a tuple)
SCHEMA: dict[str, dict[str, str]] = {name: {key: {"tuple": "list"}.get(type_name(f), type_name(f))
                                            for key, f in keys.items()} for name, keys in FIELDS.items()}
TOP_KEYS = ("food",) + tuple(SCHEMA)


def allowed_values(section: str, key: str) -> str:
    """Human-readable description of what ``section.key`` accepts (from its declaration)."""
    f = FIELDS.get(section, {}).get(key)
    return describe_allowed(f) if f is not None else ""


def _suggest(section: str | None, key: str) -> str:
    """'; did you mean X?' for an unknown key, looking in the section and then everywhere."""
    if section is None:
        candidates = list(TOP_KEYS)
        dotted = [f"{s}.{k}" for s in SCHEMA for k in SCHEMA[s] if k == key]
        if dotted:
            return f"; did you mean [{dotted[0].split('.')[0]}] {key}?"
    else:
        candidates = list(SCHEMA[section])
        elsewhere = [s for s in SCHEMA if s != section and key in SCHEMA[s]]
        if elsewhere:
            return f"; did you mean {elsewhere[0]}.{key}?"
    close = difflib.get_close_matches(key, candidates, n=1, cutoff=0.5)
    if close:
        return f"; did you mean {close[0] if section is None else f'{section}.{close[0]}'}?"
    return ""


def _label(path: Path | str | None) -> str:
    return str(path) if path is not None else "<config>"


def _fail(path, where: str, problem: str, allowed: str | None = None) -> ConfigError:
    tail = f"; allowed: {allowed}" if allowed else ""
    return ConfigError(f"{_label(path)}: {where}: {problem}{tail}")


# ----------------------------------------------------------------------------- reading
def read_toml(path: Path) -> dict[str, Any]:
    """Parse a TOML file; ConfigError if it is missing, unreadable or malformed."""
    try:
        text = Path(path).read_bytes()
    except FileNotFoundError:
        raise ConfigError(f"{_label(path)}: file not found") from None
    except IsADirectoryError:
        raise ConfigError(f"{_label(path)}: is a directory, expected a TOML file") from None
    except OSError as err:
        raise ConfigError(f"{_label(path)}: cannot read: {err.strerror}") from None
    try:
        return tomllib.loads(text.decode("utf-8"))
    except UnicodeDecodeError:
        raise ConfigError(f"{_label(path)}: not UTF-8 text") from None
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{_label(path)}: invalid TOML: {err}") from None


_BARE_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_\-]*")


def parse_override(text: str, origin: str = "--set") -> tuple[str, str | None, Any]:
    """Split ``section.key=value`` (or ``food=name``) into (section, key, value).

    The value is parsed as a TOML value; a bare word such as ``moisture`` is taken as a string.
    """
    name, sep, raw = text.partition("=")
    name, raw = name.strip(), raw.strip()
    if not sep or not name or not raw:
        raise ConfigError(f"{origin}: {text!r}: expected section.key=value")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        if _BARE_WORD.fullmatch(raw) and raw not in ("true", "false", "nan", "inf"):
            value = raw
        else:
            raise ConfigError(f"{origin}: {name}: cannot parse value {raw!r} as TOML "
                              "(strings need quotes if they are not a single word)") from None
    parts = name.split(".")
    if parts == ["food"]:
        return "food", None, value
    if len(parts) != 2 or not all(parts):
        raise ConfigError(f"{origin}: {name}: expected section.key=value"
                          + (_suggest(None, parts[-1]) if parts[-1] else ""))
    return parts[0], parts[1], value


def apply_overrides(sections: dict[str, dict], texts) -> dict[str, dict]:
    """``sections`` (section → {key: value}, as ModelParams.for_food takes them) with each
    ``section.key=value`` of ``texts`` (:func:`parse_override`) set in it; for scripts' ``--set``."""
    for text in texts:
        section, key, value = parse_override(text)
        sections.setdefault(section, {})[key] = value
    return sections


def _merge_override(data: dict[str, Any], section: str, key: str | None, value: Any) -> None:
    if key is None:
        data[section] = value
        return
    table = data.setdefault(section, {})
    if not isinstance(table, dict):
        data[section] = table = {}
    table[key] = value


def _check_structure(data: dict[str, Any], path) -> None:
    """Unknown sections/keys and non-table sections → ConfigError with a suggestion."""
    for name, value in data.items():
        if name not in TOP_KEYS:
            raise _fail(path, name, "unknown key" + _suggest(None, name),
                        "food, " + ", ".join(f"[{s}]" for s in SCHEMA))
        if name == "food":
            continue
        if not isinstance(value, dict):
            raise _fail(path, name, f"expected a table [{name}], got {value!r}")
        for key in value:
            if key not in SCHEMA[name]:
                raise _fail(path, f"{name}.{key}", "unknown key" + _suggest(name, key),
                            ", ".join(SCHEMA[name]))


def _coerce_section(section: str, values: dict[str, Any]) -> dict[str, Any]:
    """Integers given for float keys become floats (so resolved configs and hashes are canonical)."""
    out = {}
    for key, value in values.items():
        if SCHEMA[section].get(key) == "float" and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        out[key] = value
    return out


def _parse_states(raw: Any, path) -> tuple[float, ...]:
    where = "sweep.states"
    allowed = allowed_values("sweep", "states")
    if not isinstance(raw, list) or not raw:
        raise _fail(path, where, f"expected a non-empty list, got {raw!r}", allowed)
    states: list[float] = []
    for value in raw:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise _fail(path, where, f"expected numbers, got {value!r}", allowed)
        value = float(value)
        if not math.isfinite(value) or not 0.0 < value <= 1.0:
            raise _fail(path, where, f"{value!r} is outside (0, 1]", allowed)
        if value in states:
            raise _fail(path, where, f"{value!r} appears twice", allowed)
        states.append(value)
    if 1.0 not in states:
        raise _fail(path, where, "must contain the fresh state 1.0 (results are normalised by it)", allowed)
    names = [f"{s:.2f}" for s in states]
    for i, name in enumerate(names):
        if names.index(name) != i:
            raise _fail(path, where, f"{states[names.index(name)]!r} and {states[i]!r} both round to "
                        f"x{name} (state folders use 2 decimals)", allowed)
    return tuple(states)


def _parse_output(raw: dict[str, Any], path) -> OutputOptions:
    values = _coerce_section("output", raw)
    for key, value in values.items():
        try:
            check_value("output", key, value, FIELDS["output"][key])
        except ValueError as err:
            raise _params_error(err, path) from None
    return OutputOptions(**values)


_WHERE = re.compile(r"^([a-z_]+)\.([a-z_0-9]+): ")


# keys named when a problem comes from a combination of values rather than one key
_GUESS_KEYS = "cell.diameter_m/cell.turgor_fresh_pa/cell.wall_shear_modulus_pa/cell.wall_thickness_m"


def _params_error(err: ValueError, path) -> ConfigError:
    """Turn a ModelParams ValueError ('section.key: ...') into a ConfigError with allowed values."""
    message = str(err)
    if not re.match(r"^[a-z_]+(\.[a-z_0-9]+)?: ", message):
        # raised by a derived quantity (e.g. the wall law cannot hold the turgor): name the inputs
        message = f"{_GUESS_KEYS}: {message}"
    match = _WHERE.match(message)
    if match and "allowed:" not in message and "is not one of" not in message and match.group(1) in SCHEMA:
        allowed = allowed_values(match.group(1), match.group(2))
        if allowed:
            message += f"; allowed: {allowed}"
    return ConfigError(f"{_label(path)}: {message}")


def _check_scales(params: ModelParams, path) -> None:
    """Values each within its bounds can still combine into a cell that cannot be laid out or stepped
    (e.g. a 1e-300 m diameter underflows the particle volume, a spacing wider than the cell leaves no
    fluid): check the scales the engine divides by and name the keys that set them."""
    p = params
    d = p.derived
    tiny = 1e-250  # well above underflow of the products the engine forms (x**3, x**2 / y)
    outer = d.radius - p.resolution.layout_gap * d.spacing
    if not (math.isfinite(outer) and outer > d.spacing):
        raise _fail(path, "resolution.fluid_spacing_m", f"fluid spacing {d.spacing:.3g} m leaves no room for fluid "
                    f"in a cell of diameter {p.cell.diameter_m:.3g} m (cell.diameter_m); lower "
                    "resolution.fluid_spacing_m or resolution.fluid_spacing_factor")
    f, n = p.fluid, p.numerics
    sound = lambda: theory.sound_speed(f.modulus_pa, f.density_kg_m3)  # noqa: E731
    rho_start = lambda: theory.density_at_pressure(f.density_kg_m3, f.modulus_pa, p.cell.turgor_fresh_pa)  # noqa: E731
    scales = [
        ("cell.diameter_m", "fluid particle volume (spacing^3)", lambda: d.spacing**3),
        ("fluid.density_kg_m3", "fluid particle mass", lambda: f.density_kg_m3 * d.spacing**3),
        ("fluid.modulus_pa", "fluid particle mass at the fresh turgor", lambda: rho_start() * d.spacing**3),
        ("fluid.modulus_pa", "speed of sound sqrt(K/rho0)", sound),
        ("wall.mass_fraction", "wall particle mass", lambda: d.wall_mass_total / d.n_wall),
        ("numerics.cfl_acoustic", "acoustic time step", lambda: n.cfl_acoustic * d.h / sound()),
        ("fluid.viscosity_pa_s", "viscous time step",
         lambda: n.cfl_viscous * f.density_kg_m3 * d.h**2 / f.viscosity_pa_s),
        ("wall.permeability_m_pa_s", "transfer time", lambda: d.transfer_time_fresh),
    ]
    evaluated = []
    for key, what, compute in scales:
        try:
            value = float(compute())
        except (ZeroDivisionError, OverflowError, ValueError):
            value = math.nan
        evaluated.append((key, what, value))
    scales = evaluated
    for key, what, value in scales:
        if not (math.isfinite(value) and tiny < value < 1.0 / tiny):
            raise _fail(path, key, f"the {what} is {value:.3g}, outside what the engine can represent; "
                        "the value (or its combination with the others) is not physical",
                        allowed_values(*key.split(".")))
    for key in ("cfl_force", "cfl_spring", "cfl_contact"):
        if getattr(p.numerics, key) < 1e-12:
            raise _fail(path, f"numerics.{key}", f"{getattr(p.numerics, key)!r} would stall the time step",
                        "a number in [1e-12, 1]")


def _check_food_keys(food: str, cell: dict[str, Any], path) -> None:
    """The top-level ``food`` (the preset) and ``[cell] food`` (the label of the cell values) must
    agree; ``[cell] food = "custom"`` marks cell values changed from the preset and is allowed."""
    cell_food = cell.get("food") if isinstance(cell, dict) else None
    if cell_food is None or cell_food == food or cell_food == "custom":
        return
    raise _fail(path, "cell.food", f"{cell_food!r} disagrees with the top-level food = {food!r}; set both to "
                "the same food, or cell.food = 'custom' for cell values changed from the preset",
                f"{food!r} (the top-level food) or 'custom'")


# ----------------------------------------------------------------------------- resolving
def resolve_data(data: dict[str, Any], path: Path | str | None = None,
                 overrides: tuple[str, ...] | list[str] = ()) -> RunConfig:
    """Resolve parsed TOML ``data`` plus ``--set`` overrides into a validated :class:`RunConfig`."""
    data = {k: (dict(v) if isinstance(v, dict) else v) for k, v in data.items()}
    _check_structure(data, path)
    origin = f"{_label(path)}: --set"
    for text in overrides:
        section, key, value = parse_override(text, origin)
        if section not in TOP_KEYS:
            raise _fail(origin, section, "unknown section" + _suggest(None, section),
                        "food, " + ", ".join(SCHEMA))
        if key is not None and key not in SCHEMA[section]:
            raise _fail(origin, f"{section}.{key}", "unknown key" + _suggest(section, key),
                        ", ".join(SCHEMA[section]))
        _merge_override(data, section, key, value)

    food = data.get("food", None)
    if food is None:
        raise _fail(path, "food", "missing top-level key naming the preset", ", ".join(food_names()))
    if not isinstance(food, str) or food not in food_names():
        raise _fail(path, "food", f"unknown food {food!r}" + (
            f"; did you mean {difflib.get_close_matches(food, food_names(), 1)[0]}?"
            if isinstance(food, str) and difflib.get_close_matches(food, food_names(), 1) else ""),
            ", ".join(food_names()))

    _check_food_keys(food, data.get("cell", {}), path)
    sections = {name: _coerce_section(name, data[name]) for name in SECTIONS if name in data}
    try:
        params = ModelParams.for_food(food, **sections).validate()
    except ValueError as err:
        raise _params_error(err, path) from None
    except (TypeError, ZeroDivisionError, OverflowError) as err:  # defensive: odd values past validation
        raise ConfigError(f"{_label(path)}: {_GUESS_KEYS}: invalid parameters: {err}") from None
    _check_scales(params, path)

    states = _parse_states(data.get("sweep", {}).get("states", list(DEFAULT_STATES)), path)
    output = _parse_output(data.get("output", {}), path)
    return RunConfig(food=food, params=params, states=states, output=output,
                     source=Path(path) if path is not None else None, overrides=tuple(overrides))


def resolve_config(path: Path | str, overrides: tuple[str, ...] | list[str] = ()) -> RunConfig:
    """Read ``path`` and resolve it with ``overrides`` (``section.key=value`` strings)."""
    return resolve_data(read_toml(Path(path)), path, overrides)


def resolved_toml(run_config: RunConfig) -> str:
    """The resolved config as TOML text, with a header naming its source."""
    import tomli_w

    head = "# Fully resolved cellshrink config (preset + file + --set); rerunnable as is.\n"
    if run_config.source is not None:
        head += f"# source: {run_config.source}\n"
    for text in run_config.overrides:
        head += f"# --set {text}\n"
    return head + tomli_w.dumps(run_config.to_toml_dict())


# How a state's particles are numbered (engine/layout, docs/model.md D16). Checkpoints, final particles
# and a drying-path state's start hold particles in this numbering, so it is part of a state's identity:
# a result, checkpoint or start written in another numbering does not hold.
PARTICLE_NUMBERING = "fluid-morton/wall-morton"


def config_hash(run_config: RunConfig, nominal: float) -> str:
    """sha256 of the canonical physics parameters plus the state's nominal X/X0 and the particle
    numbering (:data:`PARTICLE_NUMBERING`)."""
    canonical = json.dumps({"params": run_config.params.to_dict(), "nominal": float(nominal),
                            "numbering": PARTICLE_NUMBERING},
                           sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(canonical.encode("utf-8")).hexdigest()
