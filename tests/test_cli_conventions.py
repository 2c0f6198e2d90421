"""The conventions of a scientific command line, through the real CLI (no simulation runs here):
-h/--help, --version, shell completion, defaults in the help, --out/-o, --quiet/--verbose, --json,
and a one-line error when the two food keys of a config disagree."""

from __future__ import annotations

import json
import re
import shutil
import sys
from importlib.metadata import version
from pathlib import Path

import pytest

from clitools import ROOT, SMOKE, cli, listing, one_line

COMMANDS = ["run", "list", "validate", "merge", "slurm", "plot", "render"]


def _help_text(*args) -> str:
    done = cli(*args, env={"COLUMNS": "200"})
    assert done.returncode == 0, done.stderr
    return re.sub(r"[│╭╮╰╯─]", " ", done.stdout)


@pytest.fixture(scope="module")
def helps() -> dict:
    """`--help` of the top level (key None) and of every command, each asked once."""
    return {command: _help_text(*([command] if command else []), "--help") for command in [None] + COMMANDS}


@pytest.mark.parametrize("command", [None] + COMMANDS)
def test_help(helps, command):
    text = helps[command]
    assert "Usage" in text
    assert _help_text(*([command] if command else []), "-h") == text  # -h is --help
    if command is None:
        for name in COMMANDS:
            assert re.search(rf"^\s+{name}\s", text, re.M), name
        assert "--install-completion" in text and "--show-completion" in text and "--version" in text


def test_version():
    done = cli("--version")
    assert done.returncode == 0 and done.stdout.strip() == f"cellshrink {version('cellshrink')}"


def test_shell_completion_of_the_installed_entry_point():
    entry = Path(sys.executable).parent / "cellshrink"
    exe = str(entry) if entry.exists() else shutil.which("cellshrink")
    if exe is None:
        pytest.skip("the cellshrink entry point is not installed")
    import subprocess

    from clitools import env_for

    for words, cword, expected in (("cellshrink va", "1", "validate"), ("cellshrink run --jo", "2", "--jobs")):
        done = subprocess.run([exe], capture_output=True, text=True, timeout=60,
                              env=env_for({"_CELLSHRINK_COMPLETE": "complete_bash", "COMP_WORDS": words,
                                           "COMP_CWORD": cword}))
        assert done.returncode == 0 and expected in done.stdout.split(), (words, done.stdout, done.stderr)


@pytest.mark.parametrize("command, defaults", [
    ("run", ["[default: runs/<config stem>]", "[default: usable CPUs", "[default: all]",
             "[default: $SLURM_ARRAY_TASK_ID if set]"]),
    ("slurm", ["[default: output.threads_per_worker]", "[default: the partition's]"]),
    ("plot", ["[default: DIR/metrics.png", "[default: area_section_norm+area_surface_norm"]),
    ("render", ["[default: z]", "[default: 4]", "[default: DIR/montage.png", "[default: 1.0, 0.5, 0.2, 0.1"]),
])
def test_help_shows_defaults(helps, command, defaults):
    text = " ".join(helps[command].split())
    for default in defaults:
        assert " ".join(default.split()) in text, (command, default)


@pytest.mark.parametrize("command", ["run", "slurm", "plot", "render"])
def test_out_everywhere_with_short_form(helps, command):
    text = helps[command]
    assert re.search(r"--out\s+-o\s", text), text


@pytest.mark.parametrize("command", COMMANDS)
def test_quiet_and_verbose(helps, command):
    text = helps[command]
    if command in ("list", "validate"):
        assert "--json" in text
        return
    assert re.search(r"--quiet\s+-q\s", text) and re.search(r"--verbose\s+-v\s", text)


def test_quiet_with_verbose_is_bad_input(tmp_path):
    done = cli("merge", tmp_path, "-q", "-v")
    assert done.returncode == 2 and "--quiet and --verbose" in one_line(done.stderr)


def test_list_json():
    done = cli("list", SMOKE, "--json")
    assert done.returncode == 0, done.stderr
    data = json.loads(done.stdout, parse_constant=lambda name: pytest.fail(f"not JSON: {name}"))
    assert data["food"] == "apple" and [s["nominal"] for s in data["states"]] == [1.0, 0.5]
    assert set(data["states"][1]) == {"index", "nominal", "turgor_target_pa", "start", "starts_from", "folder"}
    assert data["states"][1]["folder"] == "states/01_x0.50" and data["states"][0]["turgor_target_pa"] == 200000.0
    assert [s["starts_from"] for s in data["states"]] == [None, None]
    path = json.loads(cli("list", SMOKE, "--json", "--set", "drying.start=previous").stdout)["states"]
    assert [(s["start"], s["starts_from"]) for s in path] == [("fresh", None), ("previous", 0)]


def test_validate_json():
    done = cli("validate", SMOKE, "--json")
    assert done.returncode == 0, done.stderr
    data = json.loads(done.stdout, parse_constant=lambda name: pytest.fail(f"not JSON: {name}"))
    assert data["ok"] is True and data["food"] == "apple" and data["n_wall"] == 162
    assert data["n_total"] == data["n_fluid"] + data["n_wall"]
    assert data["dt_s"] > 0 and data["dt_limiter"] and len(data["states"]) == 2
    assert data["states"][0]["estimated_steps"] > 0 and data["total_steps"] > 0


def test_validate_resolved_prints_what_a_run_writes(tmp_path):
    """--resolved prints the config.resolved.toml a run writes (every key, --set included), checked
    first; with --json it is bad input, one line."""
    import tomllib

    from cellshrink.config import FIELDS, resolve_config
    from cellshrink.sweep.output import prepare_output

    sets = ("--set", "steady.max_steps=700", "--set", "output.dump_every=7")
    done = cli("validate", SMOKE, "--resolved", *sets)
    assert done.returncode == 0, done.stderr
    run_config = resolve_config(SMOKE, ["steady.max_steps=700", "output.dump_every=7"])
    prepare_output(run_config, tmp_path / "out", force=False)  # what `cellshrink run` writes first
    assert done.stdout == (tmp_path / "out" / "config.resolved.toml").read_text(encoding="utf-8")
    data = tomllib.loads(done.stdout)
    assert data["steady"]["max_steps"] == 700 and data["output"]["dump_every"] == 7
    assert all(set(data[section]) == set(keys) for section, keys in FIELDS.items())
    both = cli("validate", SMOKE, "--resolved", "--json")
    assert both.returncode == 2 and both.stdout == ""
    assert one_line(both.stderr) == "--resolved and --json: choose one (--resolved prints TOML)"
    bad = cli("validate", SMOKE, "--resolved", "--set", "steady.max_steps=0")
    assert bad.returncode == 2 and bad.stdout == "" and "steady.max_steps" in one_line(bad.stderr)


def test_list_and_validate_text():
    done = cli("list", SMOKE)
    lines = done.stdout.strip().splitlines()
    assert done.returncode == 0 and len(lines) == 3
    assert "00_x1.00" in lines[1] and "fresh" in lines[1] and "2e+05" in lines[1]
    done = cli("validate", SMOKE)
    assert done.returncode == 0, done.stderr
    for part in ("apple", "162 wall", "dt =", "limited by", "lambda_fresh", "estimated cost", "particle-steps/s"):
        assert part in done.stdout, done.stdout


def test_validate_warns_about_a_dashpot_beyond_its_stable_range():
    done = cli("validate", SMOKE)
    assert done.returncode == 0 and "warning" not in done.stdout, done.stdout
    done = cli("validate", SMOKE, "--set", "wall.damping_ratio=100")
    assert done.returncode == 0, done.stderr
    assert "warning" in done.stdout and "gamma*dt/m_w" in done.stdout and "D11" in done.stdout, done.stdout


def test_validate_warns_about_the_drying_path_into_buckled_states_with_shepard():
    """Only without the ambient pressure of D13: with it (the default) the path converged."""
    states = "sweep.states=[1.0, 0.5, 0.1]"
    gauge = "numerics.background_pressure_ratio=0"
    done = cli("validate", SMOKE, "--set", states, "--set", "drying.start=previous", "--set", gauge)
    assert done.returncode == 0, done.stderr
    warning = [line for line in done.stdout.splitlines() if "warning" in line and "opens a cavity" in line]
    assert len(warning) == 1, done.stdout
    assert "X/X0 = 0.1 " in warning[0] and "0.5" not in warning[0] and "density_correction" in warning[0]
    for fine in (["--set", "numerics.density_correction=none", "--set", "drying.start=previous", "--set", gauge],
                 ["--set", "drying.start=estimate", "--set", gauge], ["--set", "drying.start=previous"]):
        done = cli("validate", SMOKE, "--set", states, *fine)
        assert done.returncode == 0 and "opens a cavity" not in done.stdout, done.stdout


def test_validate_warns_about_the_contact_designed_for_the_ambient_in_buckled_states():
    states = "sweep.states=[1.0, 0.5, 0.1]"
    done = cli("validate", SMOKE, "--set", states, "--set", "contact.design_pressure=ambient")
    assert done.returncode == 0, done.stderr
    warning = [line for line in done.stdout.splitlines() if "warning" in line and "design_pressure" in line]
    assert len(warning) == 1 and "X/X0 = 0.1 " in warning[0] and "0.5" not in warning[0] and "D14" in warning[0]
    for fine in (["--set", states], ["--set", "sweep.states=[1.0, 0.5]", "--set", "contact.design_pressure=ambient"]):
        done = cli("validate", SMOKE, *fine)
        assert done.returncode == 0 and "warning" not in done.stdout, done.stdout


def test_validate_names_the_regime_of_each_state_and_the_rest_point():
    done = cli("validate", ROOT / "configs" / "apple.toml")
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert any("X_rest = 1/lambda_fresh^3 = 0.160" in line for line in lines), done.stdout
    assert any(" 1.00 " in line and "wall in tension" in line for line in lines)
    assert any(" 0.10 " in line and "compressed (buckles)" in line and "r0 follows the wall" in line for line in lines)
    turgor = cli("validate", ROOT / "configs" / "apple.toml", "--set", "drying.mode=turgor")
    assert "the seed study's mode" in turgor.stdout and "cannot reach below X/X0 = 0.149" in turgor.stdout
    data = json.loads(cli("validate", SMOKE, "--json").stdout)
    assert data["x_rest"] == pytest.approx(0.160, abs=0.001) and data["states"][1]["regime"] == "wall in tension"


@pytest.mark.parametrize("command", ["run", "validate", "list", "slurm"])
def test_food_keys_must_agree(tmp_path, command):
    cfg = tmp_path / "mixed.toml"
    cfg.write_text(SMOKE.read_text().replace('food = "apple"', 'food = "apple"\n[cell]\nfood = "carrot"', 1))
    args = [command, cfg] + (["--out", tmp_path / "out"] if command in ("run", "slurm") else [])
    before = listing(tmp_path)
    done = cli(*args, cwd=tmp_path)
    assert done.returncode == 2
    line = one_line(done.stderr)
    assert str(cfg) in line and "cell.food" in line and "'carrot'" in line and "'apple'" in line
    assert "allowed: 'apple' (the top-level food) or 'custom'" in line
    assert listing(tmp_path) == before


def test_food_keys_through_set():
    """The same through --set; and 'custom' is the way to say the cell values were changed."""
    done = cli("validate", SMOKE, "--set", "cell.food=grape")
    assert done.returncode == 2 and "cell.food" in one_line(done.stderr)
    assert cli("list", SMOKE, "--set", "cell.food=custom").returncode == 0


def test_validate_names_the_ambient_pressure_and_the_states_below_rest():
    done = cli("validate", ROOT / "configs" / "apple.toml")
    line = [x for x in done.stdout.splitlines() if x.strip().startswith("ambient pressure")]
    assert len(line) == 1, done.stdout
    assert "3185 Pa (4 x the wall's buckling pressure 796.3 Pa)" in line[0] and "X/X0 = 0.1;" in line[0], line[0]
    assert line[0].endswith("once the wall is released (contact.descent_design = ambient)"), line[0]
    absolute = cli("validate", ROOT / "configs" / "apple.toml", "--set", "numerics.background_pressure_pa=5000")
    assert "5000 Pa (numerics.background_pressure_pa)" in absolute.stdout, absolute.stdout
    off = cli("validate", ROOT / "configs" / "apple.toml", "--set", "numerics.background_pressure_ratio=0")
    assert off.returncode == 0 and "ambient pressure" not in off.stdout


def test_validate_names_the_states_with_the_shorter_steady_window():
    """D15: validate says which states are judged over sphere_window × the window (the spheres that
    hold their target mass from the layout), and lists none where it changes nothing."""
    def line(*args):
        done = cli("validate", *args)
        assert done.returncode == 0, done.stdout + done.stderr
        return [x.strip() for x in done.stdout.splitlines() if x.strip().startswith("steady window")]

    apple = line(ROOT / "configs" / "apple.toml")
    assert len(apple) == 1 and apple[0].startswith("steady window     0.6 x the whole window"), apple
    assert apple[0].endswith("X/X0 = 1, 0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2"), apple  # not the buckling 0.1
    path = line(ROOT / "configs" / "apple.toml", "--set", "drying.start=previous")
    assert path and path[0].endswith("X/X0 = 1"), path  # the drying path moves water: the whole window
    assert line(ROOT / "configs" / "apple.toml", "--set", "steady.sphere_window=1") == []
    assert line(ROOT / "configs" / "carrot.toml") == []  # carrot's window is the 10 µs floor either way
    plan = json.loads(cli("validate", ROOT / "configs" / "apple.toml", "--json").stdout)
    assert [st["short_window"] for st in plan["states"]] == [True] * 9 + [False]
