"""The package is built in floors: a module imports from its own floor or the floors below it,
never from a floor above (function-local imports included).

Floors, from the bottom:

====  =========================================  ==============================================
 0    ``cellshrink`` (the package root),          the ground: numbers of the model, the food
      ``compilation``, ``theory``, ``foods``,     presets, the meshes and lattices, the numba
      ``declare``, ``geometry``, ``physics``,     kernels, how a parameter is declared, and the
      ``io``                                      output contract (the run
                                                  folder's names and contents in
                                                  ``io/run_folder.py``, the metrics.csv columns
                                                  in ``io/columns.py``, the writers and readers)
 1    ``metrics``                                 shape measures of the wall mesh (plane cuts,
                                                  centroid, sections)
 2    ``sections``, ``params``                    every config key declared once; the model's
                                                  parameters and what follows from them
 3    ``engine``, ``verify``                      one state's simulation; the buckling benchmark
 4    ``config``, ``parameters_doc``              a config file resolved into a RunConfig; the
                                                  generated docs/parameters.md
 5    ``sweep``, ``slurm``                        running a sweep into a run folder, locally or
                                                  as a SLURM array
 6    ``plan``                                    what a config will run (``list``, ``validate``)
 7    ``plot``, ``render``                        figures and pictures of a run folder
 8    ``cli``                                     the commands
====  =========================================  ==============================================

A module not in the map fails the test too: a new package or top-level module gets its floor here.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "cellshrink"

FLOORS: dict[str, int] = {
    "cellshrink": 0,  # the package root itself (its __version__), not its subpackages
    "cellshrink.compilation": 0,
    "cellshrink.theory": 0,
    "cellshrink.foods": 0,
    "cellshrink.geometry": 0,
    "cellshrink.physics": 0,
    "cellshrink.io": 0,
    "cellshrink.metrics": 1,
    "cellshrink.declare": 0,
    "cellshrink.sections": 2,
    "cellshrink.params": 2,
    "cellshrink.engine": 3,
    "cellshrink.verify": 3,
    "cellshrink.config": 4,
    "cellshrink.parameters_doc": 4,
    "cellshrink.sweep": 5,
    "cellshrink.slurm": 5,
    "cellshrink.plan": 6,
    "cellshrink.plot": 7,
    "cellshrink.render": 7,
    "cellshrink.cli": 8,
}


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def floor(module: str) -> int | None:
    """The floor of a module: that of its longest prefix in :data:`FLOORS` (the bare package root
    only for ``cellshrink`` itself)."""
    parts = module.split(".")
    for n in range(len(parts), 1, -1):
        name = ".".join(parts[:n])
        if name in FLOORS:
            return FLOORS[name]
    return FLOORS["cellshrink"] if module == "cellshrink" else None


def _is_module(name: str) -> bool:
    rel = Path(*name.split("."))
    return (ROOT / rel.with_suffix(".py")).is_file() or (ROOT / rel / "__init__.py").is_file()


def imported(path: Path) -> list[tuple[int, str]]:
    """(line, module) of every cellshrink module ``path`` imports, at any depth of the file."""
    here = module_name(path)
    package = here if path.name == "__init__.py" else here.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names if a.name.split(".")[0] == "cellshrink"]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            if source.split(".")[0] != "cellshrink":
                continue
            # `from pkg import mod` imports the module pkg.mod; `from mod import name` the module mod
            for alias in node.names:
                sub = f"{source}.{alias.name}"
                out.append((node.lineno, sub if _is_module(sub) else source))
    return out


def _modules() -> list[Path]:
    return sorted(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)


def test_every_module_has_a_floor():
    missing = [module_name(p) for p in _modules() if floor(module_name(p)) is None]
    assert not missing, f"give these modules a floor in tests/test_floors.py: {missing}"


def test_no_import_runs_up_a_floor():
    upward = []
    for path in _modules():
        here = module_name(path)
        for line, target in imported(path):
            if floor(target) is not None and floor(here) is not None and floor(target) > floor(here):
                upward.append(f"{path.relative_to(ROOT)}:{line} (floor {floor(here)}) imports {target} "
                              f"(floor {floor(target)})")
    assert not upward, "imports that run up a floor:\n" + "\n".join(upward)


def test_the_map_sees_relative_and_local_imports(tmp_path):
    """The parser resolves ``from .. import x`` and imports inside functions (a check of the check)."""
    lines = dict((m, n) for n, m in imported(PACKAGE / "plan.py"))
    assert "cellshrink.sweep.cases" in lines  # imported inside state_plans
    assert "cellshrink.theory" in lines  # from . import theory
    assert floor("cellshrink.io.run_folder") == 0 and floor("cellshrink.sweep.progress") == 5
