"""The run folder on disk: creating it, its resolved config (the folder's identity), and temp files
of killed writes.

A run folder belongs to one resolved config. A run (or ``slurm``) into a folder made with another
config stops with :class:`FolderConflict` naming the keys that differ, before anything is written;
``force=True`` replaces the folder's config (the results of the old one are then never used: their
config hash does not match). Keys that change no result and no file -- the threads per worker and
the checkpoint interval -- may differ between invocations.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

from ..config import RunConfig, resolved_toml
from ..io.atomic import atomic_write_text
from ..io.run_folder import RESOLVED_CONFIG, RunFolder, RunFolderError

# per-invocation resources: they never change a result or a file of the run folder
RESOURCE_KEYS = ("output.threads_per_worker", "output.checkpoint_every_s")
MAX_LISTED = 4  # differing keys named in the one-line message
NOT_A_RUN_FOLDER = "(not a run folder of a readable config)"


class FolderConflict(RuntimeError):
    """The output folder was made with another config (or is not a run folder)."""


def flatten(data: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"cell": {"diameter_m": 1e-4}}`` → ``{"cell.diameter_m": 1e-4}``."""
    out = {}
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, name + "."))
        else:
            out[name] = value
    return out


def config_differences(old: dict[str, Any], new: dict[str, Any]) -> list[str]:
    """``section.key old -> new`` for every key (resources aside) that differs."""
    a, b = flatten(old), flatten(new)
    out = []
    for key in sorted(set(a) | set(b), key=lambda k: (k.count("."), k)):
        if key in RESOURCE_KEYS or a.get(key) == b.get(key):
            continue
        out.append(f"{key} {_show(a, key)} -> {_show(b, key)}")
    return out


def _show(flat: dict[str, Any], key: str) -> str:
    if key not in flat:
        return "(unset)"
    value = flat[key]
    return repr(value) if isinstance(value, str) else str(value)


def _listed(diffs: list[str]) -> str:
    shown = ", ".join(diffs[:MAX_LISTED])
    return shown + (f", and {len(diffs) - MAX_LISTED} more" if len(diffs) > MAX_LISTED else "")


def folder_differences(run_config: RunConfig, out_dir: Path) -> tuple[list[str] | None, bool]:
    """(the keys in which ``out_dir``'s config differs from ``run_config``, or None if it has no
    config; whether a resource key differs).

    FolderConflict if the folder's config cannot be read, or the folder is not empty and has
    no config (not a run folder)."""
    folder = RunFolder(out_dir)
    if not folder.resolved_config.exists():
        if folder.root.is_dir() and any(folder.root.iterdir()):
            raise FolderConflict(f"{out_dir}: not empty and not a cellshrink run folder (no {RESOLVED_CONFIG}); "
                                 "use --force to write into it or choose another --out")
        return None, False
    try:
        old = folder.config()
    except RunFolderError as err:
        raise FolderConflict(f"{err}; use --force to replace it or choose another --out") from None
    new = run_config.to_toml_dict()
    a, b = flatten(old), flatten(new)
    return config_differences(old, new), any(a.get(k) != b.get(k) for k in RESOURCE_KEYS)


def prepare_output(run_config: RunConfig, out_dir: Path, *, force: bool = False) -> list[str]:
    """Create the output folder and write ``config.resolved.toml``; return what ``force`` replaced.

    A folder made with the same config is used as is: its config file is rewritten only when a
    resource key (threads, checkpoint interval) changed, never by array tasks of the folder's own
    config (they call this concurrently). Another config raises FolderConflict, unless ``force``:
    then the returned list names the keys whose values were replaced (empty when nothing was).
    """
    folder = RunFolder(out_dir)
    try:
        diffs, resources = folder_differences(run_config, out_dir)
    except FolderConflict:
        if not force:
            raise
        diffs, resources = [NOT_A_RUN_FOLDER], True
    if diffs and not force:
        raise FolderConflict(f"{out_dir}: made with another config ({_listed(diffs)}); "
                             "use --force to replace it or choose another --out")
    folder.states_dir.mkdir(parents=True, exist_ok=True)
    remove_stale_run_temps(folder)
    if diffs is None or diffs or resources:
        retry_removed(lambda: atomic_write_text(folder.resolved_config, resolved_toml(run_config)))
    return diffs or []


def replaced_message(out_dir: Path, diffs: list[str]) -> str:
    """The line ``--force`` prints when it replaced a folder's config."""
    if diffs == [NOT_A_RUN_FOLDER]:
        return (f"--force: wrote {RunFolder(out_dir).resolved_config} into a folder that was not a run folder "
                "of a readable config; other files there were left as they were")
    return (f"--force: replaced {RunFolder(out_dir).resolved_config}, made with another config "
            f"({_listed(diffs)}); results of that config are not used (their states are rerun when run)")


def remove_files(paths) -> None:
    """Remove each path; missing ones are fine."""
    for path in paths:
        try:
            Path(path).unlink()
        except FileNotFoundError:
            pass


def remove_stale_run_temps(folder: RunFolder) -> None:
    """Remove temp files of killed writes of the run folder's own files (metrics.csv,
    config.resolved.toml). Another process may be writing one of these right now (array tasks, a
    merge); those writers go through :func:`retry_removed` and redo a write whose temp file vanished."""
    for path in folder.own_temp_files():
        try:
            path.unlink()
        except OSError:
            pass


def retry_removed(write: Callable[[], None], attempts: int = 5) -> None:
    """Run an atomic ``write``; redo it if its temp file was removed under it (FileNotFoundError at
    the rename) by :func:`remove_stale_run_temps` in a concurrent process."""
    for attempt in range(attempts):
        try:
            write()
            return
        except FileNotFoundError:
            if attempt == attempts - 1:
                raise
