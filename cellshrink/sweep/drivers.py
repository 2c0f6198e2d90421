"""Drivers of the case function: in this process (serial, the SLURM ``--index`` task) or on a pool.

Stopping: SIGINT/SIGTERM make the running states checkpoint and return 'interrupted'; a rerun
resumes them from their checkpoints and skips the finished ones. The pool forwards the signal to
its workers, gives them ``stop_grace_s`` to checkpoint, and records states whose worker died.

The drying path (``drying.start = "previous"``): a state that starts from the state before it is
given to the pool only when that state has an outcome, so such a sweep runs as a chain, one state
at a time, in state order; the serial driver runs in state order anyway. Whether the state may
start is decided by the case function from the files (:mod:`.chain`): after a failed predecessor
it is 'blocked'.
"""

from __future__ import annotations

import os
import queue as _queue
import signal
import time
from pathlib import Path

from ..config import RunConfig
from ..io.run_folder import RunFolder
from .case import CaseOutcome, run_case, write_failure
from .cases import StateCase, expand_states, slowest_first, state_digest
from .chain import dependencies, parallel_width
from .display import ProgressDisplay, closing_line

_STOP_SIGNAL: list[int] = []  # signal numbers received in this process


def _on_stop_signal(signum, frame) -> None:
    _STOP_SIGNAL.append(signum)


def _install_stop_handlers() -> dict:
    return {sig: signal.signal(sig, _on_stop_signal) for sig in (signal.SIGINT, signal.SIGTERM)}


def _restore_handlers(previous: dict) -> None:
    for sig, handler in previous.items():
        signal.signal(sig, handler)


def stop_exit_code() -> int | None:
    """130 after SIGINT, 143 after SIGTERM, None if no stop signal arrived."""
    if not _STOP_SIGNAL:
        return None
    return 128 + int(_STOP_SIGNAL[0])


def usable_cpus() -> tuple[int, str]:
    """(the CPUs this process may use, where that number comes from).

    Inside a SLURM allocation ``SLURM_CPUS_PER_TASK``; else the CPUs of the process's affinity
    mask (taskset, cgroup cpusets, batch systems); else the machine's CPU count."""
    raw = os.environ.get("SLURM_CPUS_PER_TASK", "").strip()
    if raw.isdigit() and int(raw) > 0:
        return int(raw), "SLURM_CPUS_PER_TASK"
    try:
        return max(1, len(os.sched_getaffinity(0))), "CPU affinity"
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1), "CPU count"


def default_jobs(threads_per_worker: int) -> tuple[int, str]:
    """(states to run at once, why): the usable CPUs divided by the threads each state uses."""
    cpus, source = usable_cpus()
    jobs = max(1, cpus // max(1, threads_per_worker))
    return jobs, f"{cpus} usable CPU(s) ({source}) / {threads_per_worker} thread(s) per state"


def _set_threads(threads: int) -> None:
    import numba

    numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))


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


# ----------------------------------------------------------------------------- pool workers
_WORKER_QUEUE = None
_WORKER_EVENT = None
_WORKER_PARENT = None
_WORKER_THREADS = None  # shared int: the numba threads a running state may use now


def _worker_init(messages, stop_event, threads: int, granted) -> None:
    global _WORKER_QUEUE, _WORKER_EVENT, _WORKER_PARENT, _WORKER_THREADS
    _install_stop_handlers()
    _WORKER_QUEUE, _WORKER_EVENT, _WORKER_PARENT, _WORKER_THREADS = messages, stop_event, os.getppid(), granted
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
                    should_stop=_worker_should_stop, threads=lambda: _WORKER_THREADS.value)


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
    folder = RunFolder(out_dir).state(case.index, case.nominal)
    try:
        folder.path.mkdir(parents=True, exist_ok=True)
        write_failure(folder, case, state_digest(run_config, case.index), message)
        with open(folder.log, "a", encoding="utf-8") as log:
            log.write(closing_line(case, "failed", message=message) + "\n")
    except OSError:
        pass


class _Pool:
    """A spawn pool running states, with the bookkeeping of messages, dead workers and stops."""

    def __init__(self, run_config: RunConfig, indices: list[int], out_dir: Path, jobs: int, force: bool,
                 display: ProgressDisplay | None, stop_grace_s: float):
        import multiprocessing as mp

        ctx = mp.get_context("spawn")
        self.run_config, self.out_dir, self.force, self.display = run_config, Path(out_dir), force, display
        self.grace = stop_grace_s
        self.messages = ctx.Queue()
        self.stop_event = ctx.Event()
        self.worker_pids: set[int] = set()
        self.running_pid: dict[int, int] = {}  # state index -> pid of the worker running it
        self.stop_time: list[float] = []
        self.cases = {c.index: c for c in expand_states(run_config)}
        self.outcomes: dict[int, CaseOutcome] = {}
        # a drying path is a chain: more workers than states that can run at once would idle
        width = parallel_width(run_config, indices)
        self.size = max(1, min(jobs, len(indices), width))
        self.threads_per_worker = run_config.output.threads_per_worker
        self.granted = ctx.RawValue("i", self.threads_per_worker)
        self.pool = ctx.Pool(processes=self.size, initializer=_worker_init,
                             initargs=(self.messages, self.stop_event, self.threads_per_worker, self.granted))
        self.pending: dict = {}
        self.waiting: dict[int, int] = {}  # state index -> the state it starts from (drying path)

    def on_signal(self, signum, frame) -> None:
        _STOP_SIGNAL.append(signum)
        self.stop_event.set()
        if not self.stop_time:
            self.stop_time.append(time.monotonic())
        for pid in list(self.worker_pids):
            try:
                os.kill(pid, signal.SIGTERM)
            except OSError:
                pass

    def drain(self, block_s: float) -> None:
        """Pass queued worker messages to the display (wait up to block_s for the first)."""
        timeout = block_s
        while True:
            try:
                kind, index, text = self.messages.get(timeout=timeout) if timeout else self.messages.get_nowait()
            except _queue.Empty:
                return
            timeout = 0.0
            if kind == "hello":
                self.worker_pids.add(index)
                if self.stop_event.is_set():
                    os.kill(index, signal.SIGTERM)
            elif kind == "running":
                self.running_pid[index] = int(text)
            elif self.display is not None:
                self.display.update(kind, index, text)

    def record(self, index: int, status: str, message: str) -> None:
        """An outcome the pool decided (the worker could not report one)."""
        case = self.cases[index]
        line = closing_line(case, status, message=message)
        self.outcomes[index] = CaseOutcome(index, case.nominal, status, False, line,
                                           RunFolder(self.out_dir).state(case.index, case.nominal).path)
        if self.display is not None:
            self.display.update("done", index, line)

    def kill_workers(self) -> None:
        # workers catch SIGTERM (to checkpoint), so Pool.terminate() alone cannot stop them
        for pid in self.worker_pids:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
        self.pool.terminate()

    def abandon(self, index: int) -> None:
        """Give up on a state's task: SIGKILL its worker if it still runs and resolve the task's
        result, so close()/join() do not wait for a result that never comes. (Pool.terminate() after
        SIGKILLing *idle* workers deadlocks: one of them holds the task queue's lock.)"""
        handle = self.pending.pop(index)
        pid = self.running_pid.get(index)
        if pid is not None:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
        try:  # private API, stable since Python 3.8: removes the job from the pool's cache
            handle._set(0, (False, RuntimeError("abandoned: the worker died or did not stop")))
        except Exception:
            pass

    def collect(self) -> None:
        """Take the results of finished tasks; a task that raised counts as failed."""
        for index, handle in list(self.pending.items()):
            if not handle.ready():
                continue
            del self.pending[index]
            try:
                self.outcomes[index] = handle.get()
            except Exception as err:  # worker crashed outside run_case's own handling
                self.record(index, "failed", f"worker error: {type(err).__name__}: {err}")

    def reap_dead(self) -> None:
        """Fail the states whose worker process died without a result."""
        for index in [i for i in self.pending if i in self.running_pid and not _process_alive(self.running_pid[i])]:
            if self.pending[index].ready():
                continue  # finished just now; collected on the next pass
            pid = self.running_pid[index]
            self.abandon(index)
            message = (f"worker process {pid} died without a result (killed by a signal, e.g. out of "
                       "memory, or crashed in compiled code)")
            _write_worker_death(self.run_config, self.cases[index], self.out_dir, message)
            self.record(index, "failed", message)

    def enforce_grace(self) -> None:
        """After a stop, give up on states whose worker has not checkpointed within the grace time."""
        if self.pending and self.stop_time and time.monotonic() - self.stop_time[0] > self.grace:
            for index in list(self.pending):
                self.record(index, "interrupted", "worker did not stop in time")
                self.abandon(index)

    def share_threads(self) -> None:
        """Once no state waits for a worker, the running states share the threads of the idle
        workers (the pool's jobs × threads per worker, split evenly): the last state of a sweep does
        not run on one thread beside idle cores. Results do not depend on the thread count."""
        running = sum(1 for i in self.pending if i in self.running_pid)
        queued = len(self.pending) - running + len(self.waiting)
        threads = self.threads_per_worker
        if running and not queued and not self.stop_event.is_set():
            threads = max(threads, self.size * self.threads_per_worker // running)
        self.granted.value = threads

    def submit(self, index: int) -> None:
        self.pending[index] = self.pool.apply_async(_worker_case, (self.run_config, index, self.out_dir, self.force))

    def release(self) -> None:
        """Submit the waiting states whose predecessor has an outcome now (the case function decides
        from the files whether they can start); after a stop, record them as not started."""
        for index, before in list(self.waiting.items()):
            if before not in self.outcomes:
                continue
            del self.waiting[index]
            if self.stop_event.is_set():
                self.record(index, "interrupted", "not started")
            else:
                self.submit(index)

    def run(self, indices: list[int]) -> list[CaseOutcome]:
        self.waiting = dependencies(self.run_config, indices)
        for index in slowest_first(self.run_config, indices):
            if index not in self.waiting:
                self.submit(index)
        while self.pending or self.waiting:
            self.drain(0.2)
            self.collect()
            self.reap_dead()
            self.enforce_grace()
            self.release()
            self.share_threads()
        self.drain(0.0)  # closing lines can arrive just after the results
        self.pool.close()  # idle workers exit on the close sentinel (never SIGKILL them: see abandon)
        self.pool.join()
        self.drain(0.0)
        return [self.outcomes[i] for i in indices]


def run_pool(run_config: RunConfig, indices: list[int], out_dir: Path, *, jobs: int, force: bool = False,
             display: ProgressDisplay | None = None, stop_grace_s: float = 120.0) -> list[CaseOutcome]:
    """Run ``indices`` on a spawn pool of ``jobs`` workers, forwarding SIGINT/SIGTERM to them."""
    pool = _Pool(run_config, indices, out_dir, jobs, force, display, stop_grace_s)
    previous = {sig: signal.signal(sig, pool.on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        return pool.run(indices)
    except BaseException:
        pool.kill_workers()
        pool.pool.join()
        raise
    finally:
        _restore_handlers(previous)
