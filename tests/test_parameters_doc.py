"""One declaration per parameter: every config key is declared with param() (default, unit, doc,
allowed values), and docs/parameters.md, generated from the declarations, is current."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from cellshrink.config import FIELDS, SCHEMA, allowed_values
from cellshrink.declare import check_value, declaration, param
from cellshrink.parameters_doc import COMMAND, render

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "parameters.md"


def test_parameters_md_is_current():
    committed = DOC.read_text(encoding="utf-8") if DOC.exists() else ""
    assert render() == committed, f"docs/parameters.md is not current; run: {COMMAND}"


def test_the_script_checks_the_file():
    done = subprocess.run([sys.executable, str(ROOT / "scripts" / "parameters_doc.py"), "--check"],
                          capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert done.returncode == 0, done.stderr


@pytest.mark.parametrize("section", list(FIELDS))
def test_every_key_is_declared_and_its_default_is_allowed(section):
    assert set(FIELDS[section]) == set(SCHEMA[section])
    text = render()
    for key, f in FIELDS[section].items():
        decl = declaration(f)
        assert decl.doc and "\n" not in decl.doc and decl.doc == decl.doc.strip(), f"{section}.{key}"
        assert allowed_values(section, key), f"{section}.{key}"
        assert f"| `{key}` |" in text, f"{section}.{key} missing from docs/parameters.md"
        if section != "sweep":  # sweep.states has its own checks (config._parse_states)
            check_value(section, key, f.default, f)


def test_param_refuses_contradictory_declarations():
    with pytest.raises(TypeError):
        param(1.0, "doc", gt=0.0, ge=0.0)
    with pytest.raises(TypeError):
        param("a", "doc", choices=("a",), le=1.0)
    f = param(0.5, "doc", unit="m", gt=0.0, lt=1.0).metadata
    assert f["cellshrink"].bounds == (0.0, True, 1.0, True) and f["cellshrink"].unit == "m"
