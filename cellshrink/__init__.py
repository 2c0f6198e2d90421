"""cellshrink: a 3-D SPH-DEM model of a single plant cell shrinking as it dries."""

__version__ = "0.1.0"
