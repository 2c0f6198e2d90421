"""cellshrink: a 3-D SPH-DEM model of a single plant cell shrinking as it dries."""

from .compilation import configure_numba

__version__ = "0.1.0"

configure_numba()  # before any kernel is compiled or loaded (docs/model.md D18)
