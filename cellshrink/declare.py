"""One declaration per parameter: a config key's default, unit, one-line doc and allowed values.

Each field of a config section (:mod:`cellshrink.sections`) is declared once, with :func:`param`::

    diameter_m: float = param(150e-6, "fresh cell diameter D0 (§2)", unit="m", gt=0.0, le=1e-2)
    kernel: str = param("wendland_c2", "SPH kernel (S1)", choices=("wendland_c2", "cubic_spline"))

The type checks and bounds of :func:`check_value`, the schema and allowed values of the config
(:mod:`cellshrink.config`) and the generated ``docs/parameters.md``
(:mod:`cellshrink.parameters_doc`) all read these declarations.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Callable

_KEY = "cellshrink"


@dataclass(frozen=True)
class Declaration:
    """What a field declares besides its default: unit, doc, bounds or choices."""

    doc: str
    unit: str = ""
    # (lower bound or None, strict?, upper bound or None, strict?); None = any value of the type
    bounds: tuple[float | None, bool, float | None, bool] | None = None
    # the allowed strings, or a function giving them (choices that depend on data, e.g. the foods)
    choices: tuple[str, ...] | Callable[[], tuple[str, ...]] | None = None
    # a description of the allowed values, for a key whose rule is checked by its own code
    allowed: str | None = None

    def allowed_choices(self) -> tuple[str, ...] | None:
        return self.choices() if callable(self.choices) else self.choices


def param(default: Any, doc: str, *, unit: str = "", gt: float | None = None, ge: float | None = None,
          lt: float | None = None, le: float | None = None, choices=None, allowed: str | None = None):
    """A dataclass field with ``default`` that declares its unit, one-line doc and allowed values:
    bounds ``gt``/``ge`` (lower, strict or not) and ``lt``/``le`` (upper), or ``choices`` (a tuple
    of strings, or a function returning one)."""
    if gt is not None and ge is not None or lt is not None and le is not None:
        raise TypeError("param: give at most one of gt/ge and one of lt/le")
    if choices is not None and not (gt is ge is lt is le is None):
        raise TypeError("param: bounds or choices, not both")
    lo, hi = (gt if gt is not None else ge), (lt if lt is not None else le)
    bounds = None if lo is None and hi is None else (lo, gt is not None, hi, lt is not None)
    choices = tuple(choices) if choices is not None and not callable(choices) else choices
    declaration = Declaration(doc=doc, unit=unit, bounds=bounds, choices=choices, allowed=allowed)
    return dataclasses.field(default=default, metadata={_KEY: declaration})


def declaration(f: dataclasses.Field) -> Declaration:
    """The declaration of field ``f``; TypeError for a field not declared with :func:`param`."""
    try:
        return f.metadata[_KEY]
    except KeyError:
        raise TypeError(f"{f.name}: not declared with cellshrink.declare.param") from None


def declared_fields(spec) -> dict[str, dataclasses.Field]:
    """key -> field of a section dataclass (class or instance), in declaration order."""
    return {f.name: f for f in dataclasses.fields(spec)}


def type_name(f: dataclasses.Field) -> str:
    """'str', 'int', 'float', 'bool' (or another annotation's name) of field ``f``."""
    return f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type))


def check_value(section: str, key: str, value, f: dataclasses.Field) -> None:
    """ValueError ``section.key: problem`` if ``value`` has the wrong type for field ``f`` or is
    outside its declared bounds or choices."""
    where = f"{section}.{key}"
    kind = type_name(f)
    decl = declaration(f)
    if kind == "bool":
        if not isinstance(value, bool):
            raise ValueError(f"{where}: expected true or false, got {value!r}")
        return
    if kind == "str":
        if not isinstance(value, str):
            raise ValueError(f"{where}: expected a string, got {value!r}")
        allowed = decl.allowed_choices()
        if allowed is not None and value not in allowed:
            raise ValueError(f"{where}: {value!r} is not one of {', '.join(allowed)}")
        return
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"{where}: expected an integer, got {value!r}")
    elif kind == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{where}: expected a number, got {value!r}")
        if not math.isfinite(value):
            raise ValueError(f"{where}: must be finite, got {value!r}")
    if decl.bounds is None:
        return
    lo, lo_strict, hi, hi_strict = decl.bounds
    if lo is not None and (value <= lo if lo_strict else value < lo):
        raise ValueError(f"{where}: must be {'>' if lo_strict else '>='} {lo:g}, got {value!r}")
    if hi is not None and (value >= hi if hi_strict else value > hi):
        raise ValueError(f"{where}: must be {'<' if hi_strict else '<='} {hi:g}, got {value!r}")


_NOUNS = {"int": "integer", "float": "finite number", "str": "string"}


def describe_allowed(f: dataclasses.Field) -> str:
    """What field ``f`` accepts, e.g. ``finite number in (0, 0.01]`` or ``fresh, ambient``."""
    decl = declaration(f)
    if decl.allowed is not None:
        return decl.allowed
    choices = decl.allowed_choices()
    if choices is not None:
        return ", ".join(choices)
    kind = type_name(f)
    noun = _NOUNS.get(kind, kind)
    if decl.bounds is None:
        return noun
    lo, lo_strict, hi, hi_strict = decl.bounds
    if hi is None:
        return f"{noun} {'>' if lo_strict else '>='} {lo:g}"
    if lo is None:
        return f"{noun} {'<' if hi_strict else '<='} {hi:g}"
    return f"{noun} in {'(' if lo_strict else '['}{lo:g}, {hi:g}{')' if hi_strict else ']'}"
