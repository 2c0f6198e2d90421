"""Running a sweep: the case function :func:`run_case` and its drivers.

* :func:`run_case` runs (or skips, or resumes) one dryness state and writes its folder.
* :func:`run_pool` runs many states on a ``spawn`` multiprocessing pool.
* :func:`run_serial` runs states in this process (the SLURM ``--index`` driver, ``--jobs 1``).
* :func:`merge_results` collects the finished states into ``metrics.csv``.

Stopping: SIGINT/SIGTERM make the running states checkpoint and return ``interrupted``; a rerun
resumes them from ``checkpoint.npz`` and skips states whose ``result.json`` matches the config.
"""

from __future__ import annotations

import datetime as _dt
import os
import queue as _queue
import signal
import sys
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from . import __version__
from .config import RunConfig, config_hash, resolve_config, resolved_toml
from .io import results as rio
from .io.atomic import atomic_write_text
from .params import turgor_target

RESOLVED_FILE = "config.resolved.toml"
LOG_FILE = "state.log"
PVD_VTU = "particles_vtu.pvd"
PVD_VTP = "particles_vtp.pvd"
PROGRESS_EVERY = 200  # engine steps between progress callbacks / log lines

# Outcome statuses. 'converged' and 'max_steps' come from the engine.
DONE_STATUSES = ("converged", "max_steps")


@dataclass(frozen=True)
class StateCase:
    """One state of the sweep."""

    index: int
    nominal: float
    turgor_target_pa: float
    start: str  # 'fresh' or 'estimate'

    @property
    def folder(self) -> str:
        return f"{self.index:02d}_x{self.nominal:.2f}"

    @property
    def label(self) -> str:
        return f"state {self.index:02d} x={self.nominal:.2f}"


@dataclass
class CaseOutcome:
    """What happened to one state in this invocation."""

    index: int
    nominal: float
    status: str  # converged | max_steps | failed | interrupted | skipped
    converged: bool
    line: str  # the closing line
    state_dir: Path

    @property
    def ok(self) -> bool:
        return self.converged and self.status in ("converged", "skipped")


def expand_states(run_config: RunConfig) -> list[StateCase]:
    """The sweep's states in config order (state_index = position in [sweep].states)."""
    p = run_config.params
    return [StateCase(i, x, turgor_target(p, x), "fresh" if x == 1.0 else p.drying.start)
            for i, x in enumerate(run_config.states)]


def state_dir(out_dir: Path, case: StateCase) -> Path:
    return Path(out_dir) / "states" / case.folder


def select_indices(run_config: RunConfig, *, index: int | None = None,
                   nominals: list[float] | None = None) -> list[int]:
    """Indices to run: all, one (``index``), or those whose nominal is in ``nominals``.

    ValueError with a one-line message on an index out of range or a nominal not in the sweep.
    """
    n = len(run_config.states)
    if index is not None:
        if not 0 <= index < n:
            raise ValueError(f"--index {index}: out of range; allowed: 0..{n - 1}")
        chosen = [index]
    else:
        chosen = list(range(n))
    if nominals is not None:
        picked = []
        for x in nominals:
            match = [i for i, s in enumerate(run_config.states) if abs(s - x) < 1e-9]
            if not match:
                raise ValueError(f"--states: {x:g} is not in the sweep; allowed: "
                                 + ", ".join(f"{s:g}" for s in run_config.states))
            picked.extend(i for i in match if i not in picked)
        chosen = [i for i in chosen if i in picked]
    return chosen


def prepare_output(run_config: RunConfig, out_dir: Path) -> None:
    """Create the output folder and write ``config.resolved.toml``."""
    out_dir = Path(out_dir)
    (out_dir / "states").mkdir(parents=True, exist_ok=True)
    text = resolved_toml(run_config)
    try:
        unchanged = (out_dir / RESOLVED_FILE).read_text(encoding="utf-8") == text
    except (OSError, UnicodeDecodeError):
        unchanged = False
    _remove_stale_run_temps(out_dir)
    if not unchanged:  # array tasks call this concurrently: rewrite only when the config changed
        _retry_removed(lambda: atomic_write_text(out_dir / RESOLVED_FILE, text))


def _remove_stale_run_temps(out_dir: Path) -> None:
    """Remove temp files of killed writes of the run folder's own files (metrics.csv,
    config.resolved.toml). Another process may be writing one of these right now (array tasks, a
    merge); those writers go through :func:`_retry_removed` and redo a write whose temp file vanished."""
    for name in (RESOLVED_FILE, rio.METRICS_FILE):
        for path in Path(out_dir).glob(f".{name}.*.tmp"):
            try:
                path.unlink()
            except OSError:
                pass


def _retry_removed(write: Callable[[], None], attempts: int = 5) -> None:
    """Run an atomic ``write``; redo it if its temp file was removed under it (FileNotFoundError at
    the rename) by :func:`_remove_stale_run_temps` in a concurrent process."""
    for attempt in range(attempts):
        try:
            write()
            return
        except FileNotFoundError:
            if attempt == attempts - 1:
                raise


# ----------------------------------------------------------------------------- formatting
def _rate(value: float) -> str:
    """1.02e6 style (no '+' or leading zero in the exponent)."""
    try:
        mantissa, exponent = f"{float(value):.2e}".split("e")
        return f"{mantissa}e{int(exponent)}"
    except (TypeError, ValueError):
        return "nan"


def closing_line(case: StateCase, status: str, stats: dict[str, Any] | None = None, message: str = "") -> str:
    """The one-line summary of a state printed on the terminal and at the end of state.log."""
    head = case.label
    if status == "failed":
        return f"{head} FAILED: {message}"
    if status == "interrupted":
        return f"{head} interrupted{': ' + message if message else ''}"
    if status == "skipped":
        return f"{head} skipped ({message})"
    s = stats or {}
    verdict = "converged" if status == "converged" else "NOT converged"
    return (f"{head} {verdict} in {s.get('steps', 0)} steps (sim {s.get('sim_time_s', 0.0):.1e} s), "
            f"dt {s.get('dt_s', 0.0):.2e} s [{s.get('dt_limiter', '?')}], "
            f"{_rate(s.get('particle_steps_per_s', float('nan')))} particle-steps/s, "
            f"{s.get('wall_time_s', 0.0):.1f} s wall")


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).astimezone().isoformat(timespec="seconds")


# ----------------------------------------------------------------------------- the case function
Report = Callable[[str, int, str], None]  # (kind: start|progress|done, state_index, text)


def _remove(paths) -> None:
    for path in paths:
        try:
            Path(path).unlink()
        except FileNotFoundError:
            pass


def _stale_temp_files(directory: Path) -> list[Path]:
    """Temp files of atomic writes (``.<name>.<random>.tmp``) left by a killed process."""
    return [p for p in Path(directory).glob(".*.tmp") if p.is_file()]


def _clean_state_dir(sdir: Path, keep_checkpoint: bool) -> None:
    # only one process runs a state at a time, so every temp file here belongs to a dead writer
    files = [sdir / rio.RESULT_FILE, sdir / rio.FAILED_FILE, sdir / "final.vtu", sdir / "final.vtp",
             sdir / "failure.vtu", sdir / "failure.vtp", *_stale_temp_files(sdir)]
    if not keep_checkpoint:
        files += [sdir / rio.CHECKPOINT_FILE, sdir / PVD_VTU, sdir / PVD_VTP, *sdir.glob("snap_*.vt[up]")]
    _remove(files)


def _snap_step(name: str) -> int | None:
    stem = Path(name).stem
    if stem.startswith("snap_") and stem[5:].isdigit():
        return int(stem[5:])
    return None


def run_case(run_config: RunConfig, state_index: int, out_dir: Path, *, force: bool = False,
             report: Report | None = None, should_stop: Callable[[], bool] | None = None) -> CaseOutcome:
    """Run state ``state_index`` of the sweep into ``out_dir/states/<NN>_x<X>/``.

    Skips the state if its result.json matches the config hash (unless ``force``), resumes from a
    matching checkpoint, writes dumps, logs and, last, result.json. Never raises for a failed
    simulation: failures become ``failed.json`` and a 'failed' outcome.
    """
    from .engine import SimulationError, run_state  # heavy import, deferred

    case = expand_states(run_config)[state_index]
    sdir = state_dir(out_dir, case)
    sdir.mkdir(parents=True, exist_ok=True)
    digest = config_hash(run_config, case.nominal)
    report = report or (lambda kind, index, text: None)

    def outcome(status: str, converged: bool, line: str) -> CaseOutcome:
        report("done", state_index, line)
        return CaseOutcome(state_index, case.nominal, status, converged, line, sdir)

    existing = rio.read_result(sdir)
    if existing is not None and existing.get("config_hash") == digest and not force:
        converged = bool(existing.get("converged"))
        note = "result.json matches the config" + ("" if converged else f"; status {existing.get('status')}")
        # a kill between writing result.json and tidying up can leave these behind
        _remove([sdir / rio.CHECKPOINT_FILE, *_stale_temp_files(sdir)])
        return outcome("skipped", converged, closing_line(case, "skipped", message=note))
    if should_stop is not None and should_stop():
        return outcome("interrupted", False, closing_line(case, "interrupted", message="not started"))

    ckpt_path = sdir / rio.CHECKPOINT_FILE
    resume = None if force else rio.read_checkpoint(ckpt_path, digest) if ckpt_path.exists() else None
    stale_ckpt = ckpt_path.exists() and resume is None
    _clean_state_dir(sdir, keep_checkpoint=resume is not None)
    log = open(sdir / LOG_FILE, "a", encoding="utf-8")

    def log_line(text: str) -> None:
        log.write(text + "\n")
        log.flush()

    # snapshot dumps: on resume keep those up to the checkpoint's step
    dumps: list[tuple[float, int]] = []
    if resume is not None:
        times = {_snap_step(f): t for t, f in rio.read_pvd(sdir / PVD_VTU) if _snap_step(f) is not None}
        resume_step = int(resume["step_count"])
        for path in [*sdir.glob("snap_*.vtu"), *sdir.glob("snap_*.vtp")]:
            step = _snap_step(path.name)
            # dumps after the checkpoint are redone; dumps the collection does not list were cut
            # short by a kill (a .vtu without its .vtp, or written just before the .pvd update)
            if step is not None and (step > resume_step or step not in times):
                _remove([path])
        for path in sorted(sdir.glob("snap_*.vtu")):
            step = _snap_step(path.name)
            if step is not None and step in times:
                dumps.append((times[step], step))
    log_line(f"# {_now()} cellshrink {__version__} {case.label} nominal {case.nominal!r} "
             f"target turgor {case.turgor_target_pa:.6g} Pa start {case.start} config {digest[:12]}")
    if stale_ckpt:
        log_line("# discarded a checkpoint that belongs to another config")
    if resume is not None:
        log_line(f"# resuming from checkpoint at step {int(resume['step_count'])}, t = {float(resume['t']):.6g} s")
        report("start", state_index, f"{case.label} resuming from step {int(resume['step_count'])}")
    else:
        report("start", state_index, f"{case.label} started ({case.start} start)")

    def write_pvds(entries: list[tuple[float, int]], final_time: float | None = None) -> None:
        for pvd, ext in ((PVD_VTU, "vtu"), (PVD_VTP, "vtp")):
            items = [(t, f"snap_{step:08d}.{ext}") for t, step in entries]
            if final_time is not None:
                items.append((final_time, f"final.{ext}"))
            rio.write_pvd(sdir / pvd, items)

    dump_every = run_config.output.dump_every
    dumped_steps = {step for _, step in dumps}

    def on_snapshot(snap) -> None:
        if snap.step % dump_every or snap.step in dumped_steps:
            return
        rio.write_snapshot(sdir, f"snap_{snap.step:08d}", snap)
        dumps.append((float(snap.time), int(snap.step)))
        dumped_steps.add(int(snap.step))
        write_pvds(dumps)

    last_report = [0.0]

    def on_progress(sim, info) -> None:
        text = (f"step {sim.step_count} t {sim.t:.4e} s dt {sim.dt:.3e} s [{sim.limiter}] "
                f"turgor {sim.turgor:.4e} Pa volume {sim.volume:.4e} m3 v_rms {sim.v_rms:.3e} m/s")
        log_line(text)
        now = time.monotonic()
        if now - last_report[0] >= 0.5:
            last_report[0] = now
            report("progress", state_index, f"{case.label} {text}")

    def on_checkpoint(arrays) -> None:
        rio.write_checkpoint(ckpt_path, arrays, digest)
        log_line(f"# checkpoint at step {int(arrays['step_count'])}")

    started = _now()
    try:
        result = run_state(
            run_config.params, case.nominal, progress=on_progress, progress_every=PROGRESS_EVERY,
            on_snapshot=on_snapshot if dump_every > 0 else None, snapshot_every=dump_every,
            resume=resume, on_checkpoint=on_checkpoint,
            checkpoint_every_s=run_config.output.checkpoint_every_s, should_stop=should_stop)
    except SimulationError as err:
        if err.snapshot is not None:
            rio.write_snapshot(sdir, "failure", err.snapshot)
        rio.write_json(sdir / rio.FAILED_FILE, {
            "state_index": state_index, "state_nominal": case.nominal, "config_hash": digest,
            "version": __version__, "message": str(err), "started": started, "finished": _now()})
        _remove([ckpt_path])
        line = closing_line(case, "failed", message=str(err))
        log_line(line)
        log.close()
        return outcome("failed", False, line)
    except Exception as err:  # an engine bug must not take the other states down
        rio.write_json(sdir / rio.FAILED_FILE, {
            "state_index": state_index, "state_nominal": case.nominal, "config_hash": digest,
            "version": __version__, "message": f"{type(err).__name__}: {err}",
            "traceback": traceback.format_exc(), "started": started, "finished": _now()})
        line = closing_line(case, "failed", message=f"{type(err).__name__}: {err}")
        log_line(line)
        log.close()
        return outcome("failed", False, line)

    if result.status == "interrupted":
        line = closing_line(case, "interrupted",
                            message=f"checkpoint saved at step {result.stats['steps']}; rerun to resume")
        log_line(line)
        log.close()
        return outcome("interrupted", False, line)

    rio.write_snapshot(sdir, "final", result.final)
    final_time = None if int(result.final.step) in dumped_steps else float(result.final.time)
    if final_time is not None or dumps:
        write_pvds(dumps, final_time)
    line = closing_line(case, result.status, result.stats)
    log_line(line)
    log.close()
    rio.write_json(sdir / rio.RESULT_FILE, {
        "state_index": state_index,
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
        "finished": _now(),
    })
    # removed only now: a kill before result.json is complete resumes from the checkpoint
    _remove([ckpt_path])
    return outcome(result.status, bool(result.converged), line)


# ----------------------------------------------------------------------------- stopping
_STOP_SIGNAL: list[int] = []  # signal numbers received in this process


def _on_stop_signal(signum, frame) -> None:
    _STOP_SIGNAL.append(signum)


def _install_stop_handlers() -> dict:
    previous = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        previous[sig] = signal.signal(sig, _on_stop_signal)
    return previous


def _restore_handlers(previous: dict) -> None:
    for sig, handler in previous.items():
        signal.signal(sig, handler)


def stop_exit_code() -> int | None:
    """130 after SIGINT, 143 after SIGTERM, None if no stop signal arrived."""
    if not _STOP_SIGNAL:
        return None
    return 128 + int(_STOP_SIGNAL[0])


def _set_threads(threads: int) -> None:
    import numba

    numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))


# ----------------------------------------------------------------------------- progress display
class ProgressDisplay:
    """One line per running state, redrawn in place on a TTY; plain lines otherwise."""

    def __init__(self, cases: list[StateCase], stream=None, tty: bool | None = None,
                 plain_progress_every_s: float = 30.0):
        self.stream = stream or sys.stdout
        self.tty = self.stream.isatty() if tty is None else tty
        self.order = [c.index for c in cases]
        self.lines = {c.index: f"{c.label} waiting" for c in cases}
        self.drawn = 0
        self.plain_every = plain_progress_every_s
        self.last_plain: dict[int, float] = {}

    def _redraw(self) -> None:
        out = self.stream
        if self.drawn:
            out.write(f"\x1b[{self.drawn}F")
        width = 160
        for index in self.order:
            out.write("\x1b[2K" + self.lines[index][:width] + "\n")
        self.drawn = len(self.order)
        out.flush()

    def update(self, kind: str, index: int, text: str) -> None:
        if self.tty:
            if index in self.lines:
                self.lines[index] = text
                self._redraw()
            return
        now = time.monotonic()
        if kind == "progress":
            if now - self.last_plain.get(index, 0.0) < self.plain_every:
                return
        self.last_plain[index] = now
        print(text, file=self.stream, flush=True)

    def message(self, text: str) -> None:
        print(text, file=self.stream, flush=True)


# ----------------------------------------------------------------------------- drivers
def run_serial(run_config: RunConfig, indices: list[int], out_dir: Path, *, force: bool = False,
               display: ProgressDisplay | None = None) -> list[CaseOutcome]:
    """Run ``indices`` one after the other in this process (SIGINT/SIGTERM → checkpoint, stop)."""
    _set_threads(run_config.output.threads_per_worker)
    previous = _install_stop_handlers()
    report = display.update if display is not None else None
    try:
        return [run_case(run_config, i, out_dir, force=force, report=report,
                         should_stop=lambda: bool(_STOP_SIGNAL)) for i in indices]
    finally:
        _restore_handlers(previous)


# worker-process globals (set by _worker_init)
_WORKER_QUEUE = None
_WORKER_EVENT = None
_WORKER_PARENT = None


def _worker_init(messages, stop_event, threads: int) -> None:
    global _WORKER_QUEUE, _WORKER_EVENT, _WORKER_PARENT
    _install_stop_handlers()
    _WORKER_QUEUE, _WORKER_EVENT, _WORKER_PARENT = messages, stop_event, os.getppid()
    _set_threads(threads)
    messages.put(("hello", os.getpid(), ""))


def _worker_should_stop() -> bool:
    # a driver killed outright (SIGKILL, OOM) cannot forward a stop: an orphaned worker checkpoints
    # and stops instead of computing on while a rerun starts the same state
    return bool(_STOP_SIGNAL) or _WORKER_EVENT.is_set() or os.getppid() != _WORKER_PARENT


def _worker_report(kind: str, index: int, text: str) -> None:
    try:
        _WORKER_QUEUE.put((kind, index, text))
    except Exception:
        pass


def _worker_case(run_config: RunConfig, index: int, out_dir: Path, force: bool) -> CaseOutcome:
    _worker_report("running", index, str(os.getpid()))
    return run_case(run_config, index, out_dir, force=force, report=_worker_report,
                    should_stop=_worker_should_stop)


def run_pool(run_config: RunConfig, indices: list[int], out_dir: Path, *, jobs: int, force: bool = False,
             display: ProgressDisplay | None = None, stop_grace_s: float = 120.0) -> list[CaseOutcome]:
    """Run ``indices`` on a spawn pool of ``jobs`` workers, forwarding SIGINT/SIGTERM to them."""
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    messages = ctx.Queue()
    stop_event = ctx.Event()
    worker_pids: set[int] = set()
    running_pid: dict[int, int] = {}  # state index -> pid of the worker running it
    stop_time: list[float] = []

    def on_signal(signum, frame) -> None:
        _STOP_SIGNAL.append(signum)
        stop_event.set()
        if not stop_time:
            stop_time.append(time.monotonic())
        for pid in list(worker_pids):
            try:
                os.kill(pid, signal.SIGTERM)
            except OSError:
                pass

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    cases = {c.index: c for c in expand_states(run_config)}
    outcomes: dict[int, CaseOutcome] = {}
    pool = ctx.Pool(processes=max(1, min(jobs, len(indices))), initializer=_worker_init,
                    initargs=(messages, stop_event, run_config.output.threads_per_worker))

    def drain(block_s: float) -> None:
        """Pass queued worker messages to the display (wait up to block_s for the first)."""
        timeout = block_s
        while True:
            try:
                kind, index, text = messages.get(timeout=timeout) if timeout else messages.get_nowait()
            except _queue.Empty:
                return
            timeout = 0.0
            if kind == "hello":
                worker_pids.add(index)
                if stop_event.is_set():
                    os.kill(index, signal.SIGTERM)
            elif kind == "running":
                running_pid[index] = int(text)
            elif display is not None:
                display.update(kind, index, text)

    def kill_workers() -> None:
        # workers catch SIGTERM (to checkpoint), so Pool.terminate() alone cannot stop them
        for pid in worker_pids:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
        pool.terminate()

    def abandon(index: int) -> None:
        """Give up on a state's task: SIGKILL its worker if it still runs and resolve the task's
        result, so close()/join() do not wait for a result that never comes. (Pool.terminate() after
        SIGKILLing *idle* workers deadlocks: one of them holds the task queue's lock.)"""
        handle = pending.pop(index)
        pid = running_pid.get(index)
        if pid is not None:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
        try:  # private API, stable since Python 3.8: removes the job from the pool's cache
            handle._set(0, (False, RuntimeError("abandoned: the worker died or did not stop")))
        except Exception:
            pass

    try:
        pending = {i: pool.apply_async(_worker_case, (run_config, i, Path(out_dir), force)) for i in indices}
        while pending:
            drain(0.2)
            for index, handle in list(pending.items()):
                if not handle.ready():
                    continue
                del pending[index]
                try:
                    outcomes[index] = handle.get()
                except Exception as err:  # worker crashed outside run_case's own handling
                    case = cases[index]
                    line = closing_line(case, "failed", message=f"worker error: {type(err).__name__}: {err}")
                    outcomes[index] = CaseOutcome(index, case.nominal, "failed", False, line,
                                                  state_dir(out_dir, case))
                    if display is not None:
                        display.update("done", index, line)
            for index in [i for i in pending if i in running_pid and not _process_alive(running_pid[i])]:
                if pending[index].ready():
                    continue  # finished just now; collected on the next pass
                pid = running_pid[index]
                abandon(index)
                case = cases[index]
                message = (f"worker process {pid} died without a result (killed by a signal, e.g. out of "
                           "memory, or crashed in compiled code)")
                _write_worker_death(run_config, case, out_dir, message)
                line = closing_line(case, "failed", message=message)
                outcomes[index] = CaseOutcome(index, case.nominal, "failed", False, line, state_dir(out_dir, case))
                if display is not None:
                    display.update("done", index, line)
            if pending and stop_time and time.monotonic() - stop_time[0] > stop_grace_s:
                for index in pending:
                    case = cases[index]
                    line = closing_line(case, "interrupted", message="worker did not stop in time")
                    outcomes[index] = CaseOutcome(index, case.nominal, "interrupted", False, line,
                                                  state_dir(out_dir, case))
                for index in list(pending):
                    abandon(index)
        drain(0.0)  # closing lines can arrive just after the results
        pool.close()  # idle workers exit on the close sentinel (never SIGKILL them: see abandon)
        pool.join()
        drain(0.0)
    except BaseException:
        kill_workers()
        pool.join()
        raise
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return [outcomes[i] for i in indices]


def _process_alive(pid: int) -> bool:
    """True while ``pid`` runs (a zombie awaiting its reaper counts as dead)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            return fh.read().rsplit(b")", 1)[1].split()[0] != b"Z"
    except (OSError, IndexError):
        return True


def _write_worker_death(run_config: RunConfig, case: StateCase, out_dir: Path, message: str) -> None:
    """failed.json (and a state.log line) for a state whose worker vanished mid-run."""
    sdir = state_dir(out_dir, case)
    try:
        sdir.mkdir(parents=True, exist_ok=True)
        rio.write_json(sdir / rio.FAILED_FILE, {
            "state_index": case.index, "state_nominal": case.nominal,
            "config_hash": config_hash(run_config, case.nominal), "version": __version__,
            "message": message, "finished": _now()})
        with open(sdir / LOG_FILE, "a", encoding="utf-8") as log:
            log.write(closing_line(case, "failed", message=message) + "\n")
    except OSError:
        pass


# ----------------------------------------------------------------------------- merge
class MergeError(RuntimeError):
    """metrics.csv cannot be built (e.g. the fresh state has no result)."""


class NotARunFolder(MergeError):
    """The folder has no config.resolved.toml."""


@dataclass
class MergeReport:
    path: Path
    merged: list[int]
    missing: list[tuple[StateCase, str]]  # (state, reason)


def merge_results(out_dir: Path, run_config: RunConfig | None = None) -> MergeReport:
    """Write ``out_dir/metrics.csv`` from the finished states' result.json files.

    States without a matching result are reported in ``missing`` and left out; MergeError if the
    fresh state (nominal 1.0) is among them.
    """
    out_dir = Path(out_dir)
    if run_config is None:
        resolved = out_dir / RESOLVED_FILE
        if not resolved.exists():
            raise NotARunFolder(f"{out_dir}: no {RESOLVED_FILE}; is this a cellshrink run folder?")
        run_config = resolve_config(resolved)
    found, missing = [], []
    for case in expand_states(run_config):
        sdir = state_dir(out_dir, case)
        result = rio.read_result(sdir)
        if result is None:
            reason = "failed (see failed.json)" if (sdir / rio.FAILED_FILE).exists() else "not finished"
            missing.append((case, reason))
        elif result.get("config_hash") != config_hash(run_config, case.nominal):
            missing.append((case, "result.json is from another config"))
        else:
            found.append(result)
    fresh = [c for c, _ in missing if c.nominal == 1.0]
    if fresh:
        case = fresh[0]
        raise MergeError(f"{out_dir}: the fresh state {case.folder} (nominal 1.0) has no valid result; "
                         f"metrics are normalised by it -- run it first (cellshrink run ... --index {case.index})")
    rows = rio.metrics_rows(found)
    path = out_dir / rio.METRICS_FILE
    _remove_stale_run_temps(out_dir)
    _retry_removed(lambda: rio.write_metrics_csv(path, rows))
    return MergeReport(path, [r["state_index"] for r in rows], missing)
