"""Which metrics a sweep figure draws, and how each is labelled and scaled.

A figure is a list of panels; a panel draws one or more metrics (columns of metrics.csv) against
X/X0, the first with a solid line, the next dashed, then dotted. ``--metrics`` takes them as text:
panels separated by commas, metrics of one panel joined by ``+``::

    area_section_norm+area_surface_norm,diameter_norm,perimeter_norm,turgor_pa   (the default)
    roundness,feret_m,section_solidity
"""

from __future__ import annotations

from dataclasses import dataclass

from ..io.columns import COLUMNS, default_panels
from ..io.tables import EXPERIMENT_METRICS

# metric -> (name in titles and legends, y label, factor from SI to the drawn unit,
#            exponent n of the isotropic law (X/X0)^n or None): the look of cellshrink.io.columns
METRIC_LOOK: dict[str, tuple[str, str, float, float | None]] = {c.name: c.look for c in COLUMNS if c.look}
# dimensionless shape ratios whose largest value (a sphere, a disc) is 1: their axes reach 1
UNIT_RATIOS = {c.name for c in COLUMNS if c.reaches_one}
LINE_STYLES = ("-", "--", ":", "-.")
STYLE_NAMES = {"-": "solid", "--": "dashed", ":": "dotted", "-.": "dash-dot"}


@dataclass(frozen=True)
class Panel:
    """One panel of the sweep figure: its metrics (first solid, then dashed, ...) and title."""

    metrics: tuple[str, ...]
    title: str

    @property
    def scale(self) -> float:
        return look(self.metrics[0])[2]

    @property
    def ylabel(self) -> str:
        return look(self.metrics[0])[1]

    @property
    def exponent(self) -> float | None:
        return look(self.metrics[0])[3]

    @property
    def normalised(self) -> bool:
        return self.metrics[0].endswith("_norm")


def look(metric: str) -> tuple[str, str, float, float | None]:
    """(name, y label, scale, isotropic exponent) of a metric; a plain look for other columns."""
    return METRIC_LOOK.get(metric, (metric, metric, 1.0, None))


def panel_for(metrics: tuple[str, ...]) -> Panel:
    if metrics == ("area_section_norm", "area_surface_norm"):
        return Panel(metrics, "cell area")
    return Panel(metrics, " and ".join(look(m)[0] for m in metrics))


DEFAULT_SPEC = ",".join("+".join(panel) for panel in default_panels())  # the panels of cellshrink.io.columns


def parse_panels(spec: str, option: str = "--metrics") -> list[Panel]:
    """Panels of a ``--metrics`` text; ValueError (one line) for an unknown or doubled metric."""
    panels, seen = [], set()
    for part in spec.split(","):
        metrics = tuple(m.strip() for m in part.split("+") if m.strip())
        if not metrics:
            continue
        for metric in metrics:
            if metric not in EXPERIMENT_METRICS:
                raise ValueError(f"{option} {spec!r}: unknown metric {metric!r}; allowed: "
                                 + ", ".join(EXPERIMENT_METRICS))
            if metric in seen:
                raise ValueError(f"{option} {spec!r}: {metric!r} is named twice")
            seen.add(metric)
        if len(metrics) > len(LINE_STYLES):
            raise ValueError(f"{option} {spec!r}: at most {len(LINE_STYLES)} metrics per panel")
        panels.append(panel_for(metrics))
    if not panels:
        raise ValueError(f"{option} {spec!r}: no metric given; e.g. {DEFAULT_SPEC}")
    return panels


DEFAULT_PANELS = parse_panels(DEFAULT_SPEC)


def with_experiment_metrics(panels: list[Panel], metrics: list[str]) -> list[Panel]:
    """``panels`` plus one panel for each experimental metric that none of them draws."""
    drawn = {m for p in panels for m in p.metrics}
    extra = [panel_for((m,)) for m in dict.fromkeys(metrics) if m not in drawn]
    return list(panels) + extra
