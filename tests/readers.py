"""Reading cellshrink's dumps back with the vtk package (ParaView's readers), for the tests."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path


def read_vtk(path: Path):
    """A .vtu or .vtp file through vtk's XML reader; fails the test if vtk reports an error."""
    import vtk

    reader = vtk.vtkXMLUnstructuredGridReader() if path.suffix == ".vtu" else vtk.vtkXMLPolyDataReader()
    errors = []
    reader.AddObserver("ErrorEvent", lambda obj, event: errors.append(event))
    reader.SetFileName(str(path))
    reader.Update()
    assert not errors, f"{path}: vtk reported an error"
    return reader.GetOutput()


def pvd_entries(path: Path) -> list[tuple[float, str]]:
    """(time, file) of every DataSet of a .pvd collection; raises on a half-written file."""
    root = ET.parse(path).getroot()
    return [(float(ds.get("timestep")), ds.get("file")) for ds in root.iter("DataSet")]
