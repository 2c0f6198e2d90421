"""Comparing two run folders number by number, timing and date fields aside (the reference tests)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

# fields that differ between identical runs: wall-clock timing (of the stepping and of the layout),
# the threads a state was given, dates; the one list of them for every test that compares runs
TIMING_COLUMNS = {"wall_time_s", "particle_steps_per_s"}
TIMING_STATS = {"wall_time_s", "layout_time_s", "particle_steps_per_s", "pair_evaluations_per_s", "threads"}
DATE_KEYS = {"started", "finished"}
# the hash of the full configuration changes whenever a config key is added (a new force law's
# switch, off or without effect in the compared states); the numbers are what must not move
IDENTITY_KEYS = {"config_hash"}


def _csv_rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def _strip_result(data: dict) -> dict:
    out = {k: v for k, v in data.items() if k not in DATE_KEYS | IDENTITY_KEYS}
    out["stats"] = {k: v for k, v in data.get("stats", {}).items() if k not in TIMING_STATS}
    return out


def differences(reference: Path, run: Path, columns: list[str] | None = None) -> list[str]:
    """Every difference between ``reference`` and ``run``: metrics.csv cell by cell (as written,
    full-precision text) and each state's result.json value by value. Only what the reference holds
    is compared (a newer version may add columns and keys). [] when they agree bit for bit."""
    out = []
    if (reference / "metrics.csv").exists():
        ref_rows, rows = _csv_rows(reference / "metrics.csv"), _csv_rows(run / "metrics.csv")
        if len(ref_rows) != len(rows):
            return [f"metrics.csv: {len(rows)} rows, reference {len(ref_rows)}"]
        for i, (a, b) in enumerate(zip(ref_rows, rows)):
            for column in columns or a:
                if column not in TIMING_COLUMNS and a[column] != b.get(column):
                    out.append(f"metrics.csv row {i} {column}: {b.get(column)!r} != reference {a[column]!r}")
    for ref_result in sorted((reference / "states").glob("*/result.json")):
        result = run / "states" / ref_result.parent.name / "result.json"
        if not result.exists():
            out.append(f"{result}: missing")
            continue
        a, b = _strip_result(json.loads(ref_result.read_text())), _strip_result(json.loads(result.read_text()))
        out += _dict_differences(a, b, f"{ref_result.parent.name}/result.json")
    return out


def _dict_differences(a: dict, b: dict, where: str) -> list[str]:
    out = []
    for key, value in a.items():
        other = b.get(key, "<missing>")
        if isinstance(value, dict) and isinstance(other, dict):
            out += _dict_differences(value, other, f"{where}:{key}")
        elif value != other:
            out.append(f"{where}:{key}: {other!r} != reference {value!r}")
    return out
