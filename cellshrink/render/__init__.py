"""Pictures of the simulated cell drawn with matplotlib (no OVITO or ParaView needed).

* :func:`render_state` -- one state's ``final.vtu`` as a two-panel figure:
  (a) the wall surface in 3-D, flat-shaded by a light fixed relative to the camera so
  folds and wrinkles show; (b) a mid-plane section: the fluid particles (coloured by
  pressure) and wall particles in a slab one fluid spacing thick around the plane
  through the wall's volume centroid, plus the exact section of the wall mesh.
* :func:`render_montage` -- several states side by side on one common length scale
  (identical axis limits in every panel, so shrinkage is visible) and one pressure
  colour scale, labelled with X/X0.
* :func:`read_state`, :func:`make_section` -- the reader of a dump (a :class:`StateDump`) and
  the geometry the figures are built from; a run folder's states and their ``final.vtu`` are
  found by :class:`cellshrink.io.run_folder.RunFolder`.
* :mod:`.ovito` -- the optional OVITO rendering of ``cellshrink render --ovito``.

The section plane's normal is ``z`` by default: a drying cell stays close to a sphere,
whose principal axes are degenerate (they jump from state to state), while a fixed lab
axis gives comparable sections across the states of a sweep.  ``axis="thin"`` picks the
wall's smallest principal axis instead (useful for a flattened cell).

Figures are built on a bare Agg canvas (no pyplot, so the caller's backend is never
changed), rendered into memory and written atomically (``cellshrink.io.atomic``), as
PNG or PDF chosen by the suffix.  Problems raise ``ValueError`` with a one-line message.

Modules: :mod:`.reading` (dumps), :mod:`.section` (section geometry),
:mod:`.draw` (look and drawing helpers), :mod:`.figures` (the figures), :mod:`.ovito`.
"""

from .draw import _WALL_PARTICLE_COLOUR  # noqa: F401  (tests read the wall colour)
from .figures import make_montage_figure, make_state_figure, render_montage, render_state
from .reading import StateDump, read_state
from .section import Section, make_section

__all__ = [
    "Section",
    "StateDump",
    "make_montage_figure",
    "make_section",
    "make_state_figure",
    "read_state",
    "render_montage",
    "render_state",
]
