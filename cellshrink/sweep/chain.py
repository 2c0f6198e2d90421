"""Which results of a run folder hold, and what a drying-path state starts from.

A state's result holds when its ``result.json`` carries the state's digest
(:func:`.cases.state_digests`). On the drying path (``drying.start = "previous"``, docs/model.md
§11.7) each dried state starts from the steady particles of the state before it, which that state
leaves in ``final_particles.npz`` (written before its result.json, its digest recorded there).
The successor records the digest it started from (``started_from`` in its result.json), so a
state whose predecessor has since been rerun with another outcome (``--force`` with another
version, say) is *stale*: it is rerun, and merge lists it as missing, rather than reused silently.
A state whose predecessor has no result at all (deleted, not copied) keeps its own.

A state with ``start = "previous"`` may start only when the state before it has a result that
holds (converged or not: a state that reached ``steady.max_steps`` hands on its particles too, and
its successor's result.json says so); otherwise it is *blocked* (:class:`Blocked`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config import RunConfig
from ..io import results as rio
from ..io.run_folder import CHECKPOINT_NPZ, FINAL_PARTICLES_NPZ, RunFolder, StateFolder
from .cases import StateCase, expand_states, state_digests


class Blocked(RuntimeError):
    """A drying-path state cannot start: the state before it has no result to start from."""


@dataclass
class StateRecord:
    """One state of a run folder: its digest, its result (None unless it holds) and, if it does
    not hold, why."""

    case: StateCase
    digest: str
    result: dict | None
    reason: str | None  # None: the result holds
    stale: bool = False  # a result of this config that started from another result of the state before

    @property
    def finished(self) -> bool:
        return self.reason is None


def missing_reason(state: StateFolder, result: dict | None, digest: str) -> str | None:
    """Why a state has no result that holds, from its own files (None: it has one)."""
    if result is not None:
        if result.get("config_hash") == digest:
            return None
        return "result.json is from another config or particle numbering"
    if state.failed.exists():
        return f"failed (see {state.name}/{state.failed.name})"
    if state.checkpoint.exists():
        return f"unfinished, has a {CHECKPOINT_NPZ} (rerun to resume)"
    if state.path.exists():
        return "unfinished: started, no result"
    return "not run"


def _particles_sha(result: dict | None) -> str | None:
    entry = (result or {}).get("final_particles")
    return entry.get("sha256") if isinstance(entry, dict) else None


def records(run_config: RunConfig, out_dir: Path) -> list[StateRecord]:
    """Every state of the sweep with its result if it holds, in state order."""
    folder = RunFolder(out_dir)
    out: list[StateRecord] = []
    for case, digest in zip(expand_states(run_config), state_digests(run_config)):
        state = folder.state(case.index, case.nominal)
        result = rio.read_result(state.result)
        reason = missing_reason(state, result, digest)
        stale = False
        if reason is None and case.after is not None:
            before = out[case.after]
            started = result.get("started_from") or {}
            if before.stale:
                stale, reason = True, f"stale: started from {before.case.folder}, whose result is stale (rerun both)"
            elif before.finished and started.get("particles_sha256") != _particles_sha(before.result):
                stale, reason = True, (f"stale: started from another result of {before.case.folder} "
                                       "(rerun since); rerun it")
        out.append(StateRecord(case, digest, result if reason is None else None, reason, stale))
    return out


@dataclass
class Start:
    """What a drying-path state starts from: the particles and their provenance."""

    particles: dict[str, np.ndarray]
    started_from: dict  # the ``started_from`` entry of the state's result.json
    checkpoint_key: str  # a checkpoint holds only for the same state started from the same particles


def start_from(run_config: RunConfig, out_dir: Path, case: StateCase, recs: list[StateRecord]) -> Start:
    """The steady particles of the state before ``case`` (``case.after``); :class:`Blocked` (a
    one-line message naming that state and what to do) when it has no result that holds."""
    before = recs[case.after]
    b = before.case
    head = (f"starts from the steady particles of state {b.index:02d} x={b.nominal:.2f} "
            f"(drying.start = '{run_config.params.drying.start}'), which")
    if not before.finished:
        raise Blocked(f"{head} has no result of this config ({before.reason}); run state {b.index:02d} first "
                      f"(--index {b.index}), or the whole sweep")
    path = RunFolder(out_dir).state(b.index, b.nominal).final_particles
    particles = rio.read_particles(path)
    sha = _particles_sha(before.result)
    if particles is None or sha is None or rio.particles_digest(particles) != sha:
        raise Blocked(f"{head} has no {FINAL_PARTICLES_NPZ} that matches its result.json; rerun it "
                      f"(--force --index {b.index})")
    record = {"state_index": b.index, "state_nominal": b.nominal, "folder": b.folder,
              "config_hash": before.digest, "status": before.result.get("status"),
              "converged": bool(before.result.get("converged")), "particles_sha256": sha}
    digest = recs[case.index].digest
    return Start(particles, record, f"{digest}:from:{sha}")


def unfinished(run_config: RunConfig, out_dir: Path) -> list[int]:
    """Indices of the states without a result that holds."""
    return [r.case.index for r in records(run_config, out_dir) if not r.finished]


def dependencies(run_config: RunConfig, indices: list[int]) -> dict[int, int]:
    """state index -> the index it waits for, among ``indices`` (drying-path states whose
    predecessor runs in the same invocation)."""
    chosen = set(indices)
    return {c.index: c.after for c in expand_states(run_config)
            if c.index in chosen and c.after is not None and c.after in chosen}


def parallel_width(run_config: RunConfig, indices: list[int]) -> int:
    """How many of ``indices`` can run at once at most: those that wait for none of the others."""
    waits = dependencies(run_config, indices)
    return max(1, sum(i not in waits for i in indices))


__all__ = ["Blocked", "Start", "StateRecord", "dependencies", "missing_reason", "parallel_width", "records",
           "start_from", "unfinished", "FINAL_PARTICLES_NPZ"]
