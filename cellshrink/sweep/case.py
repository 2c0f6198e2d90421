"""One case of the sweep: run (or skip, or resume) one dryness state and write its folder.

A state's folder is finished when its ``result.json`` (written last) holds: it carries the
state's digest (:func:`.cases.state_digests`) and, on the drying path, started from the current
result of the state before it (:mod:`.chain`). A rerun skips it; an unfinished state resumes from
a matching ``checkpoint.npz`` and keeps the dumps up to the checkpoint's step. A failed
simulation never raises: it becomes ``failed.json`` (plus a ``failure`` dump when the engine had
particles to show) and a 'failed' outcome.

On the drying path (``drying.start = "previous"``) every state also leaves its steady particles in
``final_particles.npz`` (before result.json), and a dried state starts from those of the state
before it. When that state has no result, the state is 'blocked': nothing of it is written.
"""

from __future__ import annotations

import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, TextIO

from .. import __version__
from ..config import RunConfig
from ..io import history as hio
from ..io import results as rio
from ..io.run_folder import (DUMP_EXTENSIONS, FAILURE, FINAL, FINAL_PARTICLES_NPZ, RunFolder, StateFolder,
                             snap_stem, snap_step, temp_files)
from . import chain
from .cases import StateCase, expand_states, is_drying_path
from .display import closing_line, now_iso
from .output import remove_files
from .progress import ProgressTracker

PROGRESS_EVERY = 200  # engine steps between progress callbacks / log lines
REPORT_EVERY_S = 0.5  # wall seconds between progress reports to the display

# (kind: start|progress|done, state_index, payload: text, or a StateProgress dict for progress)
Report = Callable[[str, int, object], None]


@dataclass
class CaseOutcome:
    """What happened to one state in this invocation."""

    index: int
    nominal: float
    status: str  # converged | max_steps | failed | interrupted | skipped | blocked
    converged: bool
    line: str  # the closing line
    state_dir: Path

    @property
    def ok(self) -> bool:
        return self.converged and self.status in ("converged", "skipped")


def write_failure(folder: StateFolder, case: StateCase, digest: str, message: str, *,
                  started: str | None = None, trace: str | None = None) -> None:
    """``failed.json`` of a state: what failed, when, for which config."""
    data = {"state_index": case.index, "state_nominal": case.nominal, "config_hash": digest,
            "version": __version__, "message": message}
    if trace is not None:
        data["traceback"] = trace
    if started is not None:
        data["started"] = started
    data["finished"] = now_iso()
    rio.write_json(folder.failed, data)


def clean_state_dir(folder: StateFolder, keep_checkpoint: bool) -> None:
    """Remove the outputs of an earlier attempt (all of them unless a checkpoint is resumed)."""
    # only one process runs a state at a time, so every temp file here belongs to a dead writer
    files = [folder.result, folder.failed, folder.final_particles, *folder.dumps(FINAL), *folder.dumps(FAILURE),
             *temp_files(folder.path)]
    if not keep_checkpoint:
        files += [folder.checkpoint, folder.history, *(folder.pvd(ext) for ext in DUMP_EXTENSIONS),
                  *folder.snapshots()]
    remove_files(files)


class _Dumps:
    """The state's particle dumps and their .pvd time series."""

    def __init__(self, folder: StateFolder, every: int, resume: dict | None):
        self.folder = folder
        self.every = every
        self.entries: list[tuple[float, int]] = []  # (time, step) of the snapshots written
        if resume is not None:
            self._keep_until(int(resume["step_count"]))
        self.steps = {step for _, step in self.entries}

    def _keep_until(self, resume_step: int) -> None:
        """On resume keep the dumps up to the checkpoint's step that the collection lists."""
        times = {snap_step(f): t for t, f in rio.read_pvd(self.folder.pvd("vtu")) if snap_step(f) is not None}
        for path in self.folder.snapshots():
            step = snap_step(path.name)
            # dumps after the checkpoint are redone; dumps the collection does not list were cut
            # short by a kill (a .vtu without its .vtp, or written just before the .pvd update)
            if step is not None and (step > resume_step or step not in times):
                remove_files([path])
        for path in (p for p in self.folder.snapshots() if p.suffix == ".vtu"):
            step = snap_step(path.name)
            if step is not None and step in times:
                self.entries.append((times[step], step))

    def write_pvds(self, final_time: float | None = None) -> None:
        for ext in DUMP_EXTENSIONS:
            items = [(t, f"{snap_stem(step)}.{ext}") for t, step in self.entries]
            if final_time is not None:
                items.append((final_time, f"{FINAL}.{ext}"))
            rio.write_pvd(self.folder.pvd(ext), items)

    def on_snapshot(self, snap) -> None:
        if snap.step % self.every or snap.step in self.steps:
            return
        rio.write_snapshot(*self.folder.dumps(snap_stem(snap.step)), snap)
        self.entries.append((float(snap.time), int(snap.step)))
        self.steps.add(int(snap.step))
        self.write_pvds()

    def finish(self, final) -> None:
        """The final dump, listed in the collections unless a snapshot of its step is there."""
        rio.write_snapshot(*self.folder.dumps(FINAL), final)
        final_time = None if int(final.step) in self.steps else float(final.time)
        if final_time is not None or self.entries:
            self.write_pvds(final_time)


class _History:
    """The state's history.csv: the engine's samples, continued across resumes.

    Every checkpoint also writes the history so far, and a failure the history up to it. Those
    samples come from a History callback of our own (the engine's is out of reach until the run
    returns); it keeps nothing in the checkpoint, so after a resume it holds the resumed part only
    and is joined to the rows of history.csv up to the checkpoint's time. At the end the engine's
    own history is written: :func:`cellshrink.io.history.join_lines` never doubles a row, whether
    that history covers the resumed part only or (checkpointed by the engine) the whole run.
    """

    def __init__(self, folder: StateFolder, resume: dict | None):
        from ..engine.callbacks import History
        from ..engine.loop import HISTORY_EVERY

        class Samples(History):  # the engine's History, without a share of the checkpoint
            def to_arrays(self) -> dict:
                return {}

            def load(self, data: dict) -> None:
                pass

        self.path = folder.history
        self.own = Samples(HISTORY_EVERY)
        self.earlier = hio.earlier_lines(self.path, float(resume["t"])) if resume is not None else []

    def write(self, history: dict | None = None) -> None:
        later = hio.history_lines(history if history is not None else self.own.arrays())
        hio.write_history(self.path, hio.join_lines(self.earlier, later))


def _engine_callbacks(run_config: RunConfig, case: StateCase, folder: StateFolder, checkpoint_key: str, log: TextIO,
                      dumps: _Dumps, history: _History, report: Report,
                      should_stop: Callable[[], bool] | None, threads: Callable[[], int] | None) -> list:
    """Progress (log + display), dumps, checkpoints (with the history so far), the stop request and
    the thread count the driver grants."""
    from ..engine import Checkpoint, Dump, Progress, Stop, Threads

    last_report = [0.0]
    tracker = ProgressTracker(case.index, case.label, run_config.params)

    def on_progress(s, run) -> None:
        text = (f"step {s.step_count} t {s.t:.4e} s dt {s.dt:.3e} s [{s.limiter}] "
                f"turgor {s.turgor:.4e} Pa volume {s.volume:.4e} m3 v_rms {s.v_rms:.3e} m/s")
        _log(log, text)
        progress = tracker.report(s, run)
        now = time.monotonic()
        if now - last_report[0] >= REPORT_EVERY_S:
            last_report[0] = now
            report("progress", case.index, progress.to_dict())

    def on_checkpoint(arrays) -> None:
        history.write()
        rio.write_checkpoint(folder.checkpoint, arrays, checkpoint_key)
        _log(log, f"# checkpoint at step {int(arrays['step_count'])}")

    out = [history.own, Progress(on_progress, PROGRESS_EVERY),
           Checkpoint(on_checkpoint, run_config.output.checkpoint_every_s)]
    if dumps.every > 0:
        out.append(Dump(dumps.on_snapshot, dumps.every))
    if should_stop is not None:
        out.append(Stop(should_stop))
    if threads is not None:
        out.append(Threads(threads))
    return out


def _log(log: TextIO, text: str) -> None:
    log.write(text + "\n")
    log.flush()


def _result_record(run_config: RunConfig, case: StateCase, digest: str, result, resume: dict | None,
                   started: str, start: chain.Start | None, particles_sha: str | None) -> dict:
    out = {
        "state_index": case.index,
        "state_nominal": case.nominal,
        "config_hash": digest,
        "version": __version__,
        "food": run_config.food,
        "status": result.status,
        "converged": bool(result.converged),
        "start_mode": case.start,
        "resumed_from_step": int(resume["step_count"]) if resume is not None else None,
        "metrics": result.metrics,
        "stats": result.stats,
        "started": started,
        "finished": now_iso(),
    }
    if start is not None:  # the drying path: what this state started from
        out["started_from"] = start.started_from
    if particles_sha is not None:  # ... and what it hands on to the next state
        out["final_particles"] = {"file": FINAL_PARTICLES_NPZ, "sha256": particles_sha}
    return out


def _simulate(run_config: RunConfig, case: StateCase, folder: StateFolder, digest: str, log: TextIO,
              history: _History, callbacks: list, resume: dict | None, started: str, previous: dict | None):
    """(the engine's StateResult, None), or (None, the closing line) when the state failed: then
    failed.json, the history so far and (when the engine had particles to show) a failure dump."""
    from ..engine import SimulationError, run_state  # heavy import, deferred

    try:
        return run_state(run_config.params, case.nominal, previous=previous if resume is None else None,
                         callbacks=callbacks, resume=resume, resolved=case.state), None
    except SimulationError as err:
        history.write()  # how it went wrong
        if err.snapshot is not None:
            rio.write_snapshot(*folder.dumps(FAILURE), err.snapshot)
        write_failure(folder, case, digest, str(err), started=started)
        remove_files([folder.checkpoint])
        line = closing_line(case, "failed", message=str(err))
    except Exception as err:  # an engine bug must not take the other states down
        message = f"{type(err).__name__}: {err}"
        try:
            history.write()
        except Exception:
            pass
        write_failure(folder, case, digest, message, started=started, trace=traceback.format_exc())
        line = closing_line(case, "failed", message=message)
    _log(log, line)
    return None, line


def _announce(log: TextIO, report: Report, case: StateCase, digest: str, start: chain.Start | None,
              resume: dict | None, stale_ckpt: bool) -> None:
    """The head of the state's log for this attempt, and its start report."""
    _log(log, f"# {now_iso()} cellshrink {__version__} {case.label} nominal {case.nominal!r} "
              f"target turgor {case.turgor_target_pa:.6g} Pa start {case.start} config {digest[:12]}")
    if start is not None:
        fr = start.started_from
        _log(log, f"# starts from the steady particles of {fr['folder']} (status {fr['status']}, "
                  f"particles {fr['particles_sha256'][:12]})")
    if stale_ckpt:
        _log(log, "# discarded a checkpoint that belongs to another config (or another start)")
    if resume is not None:
        _log(log, f"# resuming from checkpoint at step {int(resume['step_count'])}, t = {float(resume['t']):.6g} s")
        report("start", case.index, f"{case.label} resuming from step {int(resume['step_count'])}")
    else:
        how = f"from state {case.after:02d}" if start is not None else f"{case.start} start"
        report("start", case.index, f"{case.label} started ({how})")


def run_case(run_config: RunConfig, state_index: int, out_dir: Path, *, force: bool = False,
             report: Report | None = None, should_stop: Callable[[], bool] | None = None,
             threads: Callable[[], int] | None = None) -> CaseOutcome:
    """Run state ``state_index`` of the sweep into ``out_dir/states/<NN>_x<X>/``.

    ``threads``: asked every 100 steps for the numba threads the state may use (the pool grants a
    state the threads of idle workers); None keeps the thread count as it is.

    Skips the state if its result.json holds (unless ``force``), resumes from a matching
    checkpoint, writes dumps, logs, history.csv, (drying path) final_particles.npz and, last,
    result.json. A drying-path state whose predecessor has no result is 'blocked' and writes nothing.
    """
    case = expand_states(run_config)[state_index]
    folder = RunFolder(out_dir).state(case.index, case.nominal)
    recs = chain.records(run_config, out_dir)
    digest = recs[state_index].digest
    report = report or (lambda kind, index, text: None)

    def outcome(status: str, converged: bool, line: str) -> CaseOutcome:
        # a blocked state's line is the command's error (cellshrink run prints it on stderr)
        report("blocked" if status == "blocked" else "done", state_index, line)
        return CaseOutcome(state_index, case.nominal, status, converged, line, folder.path)

    existing = recs[state_index].result
    if existing is not None and not force:
        converged = bool(existing.get("converged"))
        note = "result.json matches the config" + ("" if converged else f"; status {existing.get('status')}")
        # a kill between writing result.json and tidying up can leave these behind
        remove_files([folder.checkpoint, *temp_files(folder.path)])
        return outcome("skipped", converged, closing_line(case, "skipped", message=note))
    if should_stop is not None and should_stop():
        return outcome("interrupted", False, closing_line(case, "interrupted", message="not started"))
    start = None
    if case.after is not None:
        try:
            start = chain.start_from(run_config, out_dir, case, recs)
        except chain.Blocked as err:
            return outcome("blocked", False, closing_line(case, "blocked", message=str(err)))

    folder.path.mkdir(parents=True, exist_ok=True)
    ckpt = folder.checkpoint
    ckpt_key = digest if start is None else start.checkpoint_key
    resume = None if force else rio.read_checkpoint(ckpt, ckpt_key) if ckpt.exists() else None
    stale_ckpt = ckpt.exists() and resume is None
    clean_state_dir(folder, keep_checkpoint=resume is not None)
    with open(folder.log, "a", encoding="utf-8") as log:
        dumps = _Dumps(folder, run_config.output.dump_every, resume)
        _announce(log, report, case, digest, start, resume, stale_ckpt)
        history = _History(folder, resume)
        callbacks = _engine_callbacks(run_config, case, folder, ckpt_key, log, dumps, history, report, should_stop,
                                      threads)
        started = now_iso()
        result, failure = _simulate(run_config, case, folder, digest, log, history, callbacks, resume, started,
                                    start.particles if start is not None else None)
        if failure is not None:
            return outcome("failed", False, failure)
        if result.status == "interrupted":
            line = closing_line(case, "interrupted",
                                message=f"checkpoint saved at step {result.stats['steps']}; rerun to resume")
            _log(log, line)
            return outcome("interrupted", False, line)
        dumps.finish(result.final)
        history.write(result.history)
        # the drying path: the steady particles the next state starts from, before result.json
        particles_sha = rio.write_particles(folder.final_particles, result.particles) \
            if is_drying_path(run_config) else None
        line = closing_line(case, result.status, result.stats)
        _log(log, line)
    rio.write_json(folder.result, _result_record(run_config, case, digest, result, resume, started, start,
                                                 particles_sha))
    # removed only now: a kill before result.json is complete resumes from the checkpoint
    remove_files([ckpt])
    return outcome(result.status, bool(result.converged), line)
