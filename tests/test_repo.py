"""The repository tells a user what they need: the commands of the README and the docs exist as
written, every metrics.csv and history.csv column is documented with its unit, the README stays a
front page whose links (and the docs' links) resolve inside the repository, the license and the
citation file are there and agree with pyproject."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest
import yaml

from cellshrink.io.history import HISTORY_COLUMNS
from cellshrink.io.results import METRIC_COLUMNS
from clitools import ROOT, cli

README = (ROOT / "README.md").read_text(encoding="utf-8")
DOCS = ROOT / "docs"
COLUMNS_PAGE = (DOCS / "columns.md").read_text(encoding="utf-8")
OUTPUTS_PAGE = (DOCS / "outputs.md").read_text(encoding="utf-8")
#: every Markdown page a user reads: the front page, the changelog and the docs
PAGES = sorted([ROOT / "README.md", ROOT / "CHANGELOG.md", *DOCS.glob("*.md"), *DOCS.glob("*/*.md"),
                ROOT / "data" / "experiments" / "README.md"])
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
COMMANDS = {"run", "list", "validate", "slurm", "merge", "plot", "render"}


def _commands_in(text: str) -> dict[str, set[str]]:
    """command -> the long options a page uses with it (code blocks and tables)."""
    used: dict[str, set[str]] = {}
    text = text.replace("\\\n", " ")
    for match in re.finditer(r"cellshrink (run|list|validate|slurm|merge|plot|render)\b([^\n`|#]*)", text):
        used.setdefault(match.group(1), set()).update(re.findall(r"(?<![=\w-])(--[a-z][a-z-]*)", match.group(2)))
    return used


def test_readme_commands_and_options_exist():
    """The README shows every command; every `cellshrink COMMAND --option` that it or a page of the
    docs shows is in that command's --help."""
    assert set(_commands_in(README)) == COMMANDS
    used: dict[str, set[str]] = {}
    for page in PAGES:
        for command, options in _commands_in(page.read_text(encoding="utf-8")).items():
            used.setdefault(command, set()).update(options)
    for command, options in used.items():
        done = cli(command, "--help", env={"COLUMNS": "250"})
        assert done.returncode == 0, done.stderr
        for option in options:
            assert option in done.stdout, (command, option)


def test_readme_setup_commands():
    """The two set-up commands: a run install plus the default sweep, and the tests."""
    assert "python3 -m pip install . && cellshrink run configs/apple.toml --out runs/apple" in README
    assert "python3 -m pip install '.[test]'\npython3 -m pytest -q" in README
    assert (ROOT / "configs" / "apple.toml").exists()
    extras = PYPROJECT["project"]["optional-dependencies"]
    run_deps = " ".join(PYPROJECT["project"]["dependencies"])
    assert "vtk" not in run_deps and "ovito" not in run_deps and "pytest" not in run_deps
    assert "rich" in run_deps and "meshio" in run_deps and "pandas" in run_deps
    assert any(d.startswith("vtk") for d in extras["test"]) and any(d.startswith("pytest") for d in extras["test"])


def _documented_columns(page: str, heading: str) -> str:
    """The section of ``page`` under ``heading``, up to the next heading of any level."""
    start = page.index(heading)
    body = page[start + len(heading):]
    nxt = re.search(r"^#{1,6} ", body, flags=re.M)
    return heading + (body if nxt is None else body[:nxt.start()])


def test_every_metrics_column_is_documented_with_a_unit():
    section = _documented_columns(COLUMNS_PAGE, "# Columns of `metrics.csv`")
    rows = {}
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 3 and cells[0].startswith("`"):
            for name in re.findall(r"`([a-z0-9_]+)`", cells[0]):
                rows[name] = (cells[1], cells[2])
    for column, _ in METRIC_COLUMNS:
        assert column in rows, column
        unit, definition = rows[column]
        assert unit and len(definition) > 10, column
        suffix_unit = {"_m3": "m³", "_m2": "m²", "_m": "m", "_pa": "Pa", "_kg": "kg", "_s": "s"}
        for suffix, expected in suffix_unit.items():
            if column.endswith(suffix) and not column.endswith("_per_s"):
                assert unit == expected, (column, unit)
                break


def test_every_history_column_is_documented():
    section = _documented_columns(OUTPUTS_PAGE, "## `history.csv`")
    for column in HISTORY_COLUMNS.values():
        assert f"`{column}`" in section, column


def test_outputs_page_is_the_layout():
    from cellshrink.io import run_folder as layout

    section = _documented_columns(OUTPUTS_PAGE, "## The run folder")
    for name in (layout.RESOLVED_CONFIG, layout.METRICS_CSV, layout.METRICS_JSON, layout.RESULT_JSON,
                 layout.HISTORY_CSV, layout.STATE_LOG, "final.vtu", "final.vtp", layout.MONTAGE_PNG,
                 layout.pvd_name("vtu"), layout.pvd_name("vtp")):
        assert name in section, name


def test_license_is_mit_as_in_pyproject():
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License") and "the cellshrink developers" in text
    assert PYPROJECT["project"]["license"] == {"text": "MIT"}


def test_citation_file():
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert cff["cff-version"] == "1.2.0" and cff["type"] == "software" and cff["license"] == "MIT"
    assert cff["version"] == PYPROJECT["project"]["version"]
    seed = cff["preferred-citation"]
    assert [a["family-names"] for a in seed["authors"]] == ["Rathnayaka", "Karunasena", "Senadeera", "Gu"]
    assert seed["type"] == "article" and seed["doi"].startswith("10.") and seed["year"] == 2018
    assert all(ref["doi"].startswith("10.") for ref in cff["references"])


@pytest.mark.parametrize("picture", re.findall(r"!\[[^\]]*\]\(([^)]+)\)", README))
def test_readme_pictures_exist(picture):
    path = ROOT / picture
    assert path.is_file() and path.stat().st_size > 10_000, picture


def test_readme_is_a_front_page():
    """The README stays a front page; the detail lives on the pages it links to."""
    lines = README.splitlines()
    assert len(lines) <= 210, len(lines)
    assert not re.search(r"20\d\d-\d\d-\d\d", README), "dated passages belong in CHANGELOG.md"


def _slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower().replace("`", ""))
    return text.replace(" ", "-")


def _anchors(page: Path) -> set[str]:
    text = re.sub(r"^```.*?^```", "", page.read_text(encoding="utf-8"), flags=re.M | re.S)
    return {_slug(m.group(1)) for m in re.finditer(r"^#{1,6} (.+)$", text, flags=re.M)}


def _links(page: Path) -> list[str]:
    text = re.sub(r"^```.*?^```", "", page.read_text(encoding="utf-8"), flags=re.M | re.S)
    text = re.sub(r"`[^`\n]*`", "", text)
    return re.findall(r"\]\(([^)\s]+)\)", text)


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_links_resolve_inside_the_repository(page):
    """Every relative link (and its #anchor) of the README, the changelog and the docs points at a
    file of the repository; none leads outside it."""
    assert page.is_file(), page
    for link in _links(page):
        if re.match(r"[a-z]+:", link):  # https:, mailto:
            continue
        assert not link.startswith("../shared") and "/shared/" not in link, (page.name, link)
        target, _, anchor = link.partition("#")
        path = (page.parent / target).resolve() if target else page
        assert path.exists(), (page.name, link)
        assert ROOT in path.parents or path == ROOT, (page.name, link)
        if anchor and path.suffix == ".md":
            assert anchor in _anchors(path), (page.name, link)
