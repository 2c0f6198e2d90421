"""Merging finished states into the sweep's ``metrics.csv`` and its companion ``metrics.json``.

A partial sweep is a table too: every state with a result of the folder's config is a row (in
state order); the others are listed, with the reason, in ``missing`` (and in metrics.json). On the
drying path a result that started from another result of the state before it is stale and listed
as missing too (:mod:`.chain`).
Without the fresh state the rows cannot be normalised: ``x_over_x0`` and the ``*_norm`` columns
are NaN and a warning says so.

Every ``cellshrink run`` merges when it ends, and array tasks may end at the same moment: the
read-and-write is done under an exclusive lock on the run folder (best effort: on a file system
without locks the last writer wins, and the dependent merge job rewrites the table anyway).
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from dataclasses import dataclass, field
from pathlib import Path

from .. import __version__
from ..config import ConfigError, RunConfig, resolve_data
from ..io import results as rio
from ..io.run_folder import METRICS_CSV, RunFolder, RunFolderError
from .cases import StateCase, expand_states
from .chain import records
from .display import now_iso
from .output import remove_stale_run_temps, retry_removed


class MergeError(RuntimeError):
    """metrics.csv cannot be built."""


class NotARunFolder(MergeError):
    """The folder has no (readable) config.resolved.toml."""


@dataclass
class MergeReport:
    path: Path
    merged: list[int]
    missing: list[tuple[StateCase, str]]  # (state, reason)
    warnings: list[str] = field(default_factory=list)
    json_path: Path | None = None

    @property
    def complete(self) -> bool:
        return not self.missing


@contextlib.contextmanager
def folder_lock(root: Path):
    """An exclusive flock on the run folder itself while the block runs (best effort)."""
    try:
        fd = os.open(root, os.O_RDONLY)
    except OSError:
        yield
        return
    try:
        with contextlib.suppress(OSError):
            fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # closing the descriptor releases the lock


def folder_config(out_dir: Path) -> RunConfig:
    """The run folder's own resolved config; NotARunFolder if it has none or it does not resolve."""
    folder = RunFolder(out_dir)
    try:
        data = folder.config()
    except RunFolderError as err:
        raise NotARunFolder(str(err)) from None
    try:
        return resolve_data(data, folder.resolved_config)
    except ConfigError as err:
        raise NotARunFolder(f"{err} (the run folder's own config)") from None


def merge_results(out_dir: Path, run_config: RunConfig | None = None) -> MergeReport:
    """Write ``out_dir/metrics.csv`` (every finished state) and ``metrics.json`` (what is missing).

    ``run_config`` defaults to the folder's own ``config.resolved.toml``.
    """
    folder = RunFolder(out_dir)
    if run_config is None:
        run_config = folder_config(out_dir)
    with folder_lock(folder.root):
        found, missing = [], []
        for record in records(run_config, out_dir):
            if record.finished:
                found.append(record.result)
            else:
                missing.append((record.case, record.reason))
        warnings = []
        if found and not rio.has_fresh(found):
            fresh = next(c for c in expand_states(run_config) if c.nominal == 1.0)
            warnings.append(f"warning: {out_dir}: the fresh state {fresh.folder} has no result, so x_over_x0 and "
                            f"the *_norm columns of {METRICS_CSV} are NaN (run it: --states 1.0)")
        warnings += off_wall_warnings(found)
        rows = rio.metrics_rows(found)
        remove_stale_run_temps(folder)
        retry_removed(lambda: rio.write_metrics_csv(folder.metrics_csv, rows))
        summary = _summary(run_config, rows, missing, warnings)
        retry_removed(lambda: rio.write_json(folder.metrics_json, summary))
    return MergeReport(folder.metrics_csv, [r["state_index"] for r in rows], missing, warnings, folder.metrics_json)


# a buckled wall keeps a few per cent of its particles out of contact (folds pressed onto themselves:
# apple 0.1, 0.6-5.4 %); a dried carrot cell whose fluid came off the wall, 63 % (docs/validation.md)
OFF_WALL_WARN = 0.10


def off_wall_warnings(results: list[dict]) -> list[str]:
    """One warning per state whose fluid has come off the wall (``wall_off_fluid`` above 10 %)."""
    out = []
    for r in results:
        share = r.get("metrics", {}).get("wall_off_fluid")
        if share is not None and share > OFF_WALL_WARN:
            out.append(f"warning: state {r['state_index']:02d} x={r['state_nominal']:.2f}: {100 * share:.0f} % of the wall "
                       "particles have no fluid within the contact range, the fluid has come off the wall (its "
                       "metrics describe the wall, not a cell filled with water; docs/validation.md, carrot)")
    return out


def _summary(run_config: RunConfig, rows: list[dict], missing: list[tuple[StateCase, str]],
             warnings: list[str]) -> dict:
    """metrics.json: which states metrics.csv holds, which are missing and why."""
    cases = {c.index: c for c in expand_states(run_config)}
    merged = [r["state_index"] for r in rows]
    return {
        "metrics_csv": METRICS_CSV,
        "written": now_iso(),
        "version": __version__,
        "states_total": len(cases),
        "complete": not missing,
        "normalised": any(cases[i].nominal == 1.0 for i in merged),
        "merged": [{"state_index": i, "state_nominal": cases[i].nominal, "folder": cases[i].folder} for i in merged],
        "missing": [{"state_index": c.index, "state_nominal": c.nominal, "folder": c.folder, "reason": reason}
                    for c, reason in missing],
        "warnings": [w.removeprefix("warning: ") for w in warnings],
    }
