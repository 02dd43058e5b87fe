"""The processes skroll runs in: one run per output directory (a lock file), and local worker
processes that die with their parent.

- ``output_lock(directory, command)``: ``directory/.skroll.lock`` (pid, host name, start time, the
  command; created with O_CREAT|O_EXCL) held for the duration, removed at the end, also on an
  exception; a second holder stops at once with an :class:`OutputBusy` (a SweepError) naming the
  first; the lock of a dead process on this host is taken over.  Nested holds by one process
  count.  Every command holds the lock of its --out (``skroll sweep`` through ``run_sweep``); once
  it holds it, the temporary files dead runs left there (and in its subdirectories) are removed.
- ``process_pool(jobs)``: spawned workers, BLAS threads capped at cores / jobs, each with a
  watchdog thread on the parent pid, so a killed sweep leaves no worker behind; a ``with`` block
  left by an exception (Ctrl-C, SIGTERM) ends its workers at once instead of waiting for them.
"""

import concurrent.futures as cf
import contextlib
import ctypes
import json
import multiprocessing
import os
import socket
import threading
import time
from datetime import UTC, datetime
from pathlib import Path

from ..output import pid_alive as _pid_alive
from ..output import remove_dead_temporaries
from .points import SweepError

_THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
LOCK_NAME = ".skroll.lock"
#: a lock file that cannot be read (a holder killed between creating and writing it) is stale after this, s
LOCK_UNREADABLE_STALE_S = 30.0
#: how often a worker's watchdog looks for its parent, s
WATCHDOG_INTERVAL_S = 0.5


# ----------------------------------------------------------------------------- the output lock

_HELD = {}  # real path of a directory -> how many nested runs of this process hold its lock


class OutputBusy(SweepError):
    """The output directory is in use by another skroll run (its lock is held by a live process)."""


def _read_lock(path):
    """(raw text, holder dict or None if unreadable); raises FileNotFoundError if there is no lock."""
    text = Path(path).read_text()
    try:
        holder = json.loads(text)
        if not isinstance(holder, dict) or not isinstance(holder.get("pid"), int):
            holder = None
    except ValueError:
        holder = None
    return text, holder


def _stale(path, holder):
    """A lock is stale if its process is dead on this host, or unreadable and older than LOCK_UNREADABLE_STALE_S."""
    if holder is None:
        try:
            return time.time() - Path(path).stat().st_mtime > LOCK_UNREADABLE_STALE_S
        except FileNotFoundError:
            return True
    return holder.get("hostname") == socket.gethostname() and not _pid_alive(holder["pid"])


def _take_over(path, text):
    """Remove the stale lock whose content was text, unless another process replaced it meanwhile."""
    aside = path.with_name(f"{LOCK_NAME}.stale.{os.getpid()}")
    try:
        os.replace(path, aside)
    except FileNotFoundError:
        return
    try:
        if aside.read_text() != text:  # not the stale lock any more: someone took it over first, put it back
            with contextlib.suppress(FileExistsError):
                os.link(aside, path)
    finally:
        aside.unlink(missing_ok=True)


def _busy(directory, path, holder):
    who = (
        f"pid {holder['pid']} on {holder.get('hostname', '?')}, started {holder.get('started', '?')}"
        if holder
        else "a lock being written"
    )
    command = (holder or {}).get("command", "sweep")  # a lock without one is of a sweep (before 2026-12)
    what = "sweep" if command == "sweep" else f"skroll {command} run"
    return OutputBusy(
        f"{directory} is in use by another {what} ({who}; lock file {path}): wait for it to end or "
        f"use another --out; if that {what} is gone (another host cannot be checked), delete the lock file"
    )


def _acquire(directory, command):
    path = Path(directory) / LOCK_NAME
    me = {
        "pid": os.getpid(),
        "hostname": socket.gethostname(),
        "started": datetime.now(UTC).isoformat(timespec="seconds"),
        "command": command,
    }
    for _ in range(5):
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            try:
                text, holder = _read_lock(path)
            except FileNotFoundError:
                continue  # released meanwhile
            if not _stale(path, holder):
                raise _busy(directory, path, holder) from None
            _take_over(path, text)
            continue
        with os.fdopen(fd, "w") as file:
            file.write(json.dumps(me) + "\n")
            file.flush()
            os.fsync(file.fileno())
        return path, me
    raise OutputBusy(f"{directory}: could not take the lock {path} (other skroll runs keep taking it)")


def _release(path, me):
    with contextlib.suppress(OSError):
        if _read_lock(path)[1] == me:
            path.unlink()


@contextlib.contextmanager
def output_lock(directory, command="sweep"):
    """Hold the lock of directory (see the module docstring) for the ``with`` block, as command
    (``"sweep"``, ``"heat"``, ...: named to a second run refused); the temporary files of dead
    runs in directory and two levels below it removed once it is held.

    Nested use by one process (a calibration holding its cache while its sweeps run) is allowed.
    Raises :class:`OutputBusy` (a SweepError) if another live process holds it.
    """
    key = os.path.realpath(directory)
    if key in _HELD:
        _HELD[key] += 1
        try:
            yield Path(directory) / LOCK_NAME
        finally:
            _HELD[key] -= 1
        return
    path, me = _acquire(directory, command)
    _HELD[key] = 1
    try:
        remove_dead_temporaries(directory)
        yield path
    finally:
        del _HELD[key]
        _release(path, me)


# ----------------------------------------------------------------------------- one point


def _limit_threads(threads):
    """One point per process, so cap each process's BLAS/OpenMP threads.

    The variables reach the libraries loaded from now on (MKL, which PARDISO loads at its first
    solve); the OpenBLAS builds numpy and scipy carry are loaded already (unpickling the
    initializer imports skroll), so they are capped through their own call.
    """
    for var in _THREAD_VARIABLES:
        os.environ.setdefault(var, str(threads))
    given = os.environ["OPENBLAS_NUM_THREADS"]
    _cap_loaded_openblas(int(given) if given.isdigit() and int(given) > 0 else threads)


def _cap_loaded_openblas(threads):
    """openblas_set_num_threads(threads) on every OpenBLAS this process has loaded (Linux; the
    names of plain and scipy-openblas builds)."""
    try:
        maps = Path("/proc/self/maps").read_text()
    except OSError:
        return
    for path in sorted({line.split()[-1] for line in maps.splitlines() if "openblas" in line.rsplit("/", 1)[-1]}):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for name in ("openblas_set_num_threads", "scipy_openblas_set_num_threads", "scipy_openblas_set_num_threads64_"):
            if hasattr(lib, name):
                getattr(lib, name)(ctypes.c_int(threads))
                break


def _watch_parent(parent):
    """Exit this process as soon as its parent is gone (it is re-parented: the parent pid changes)."""
    while True:
        if os.getppid() != parent:
            os._exit(70)
        time.sleep(WATCHDOG_INTERVAL_S)


def _init_worker(threads, parent):
    """Worker initializer: cap the threads, and die with the parent (see the module docstring)."""
    _limit_threads(threads)
    threading.Thread(target=_watch_parent, args=(parent,), name="skroll-watchdog", daemon=True).start()


class _Pool(cf.ProcessPoolExecutor):
    """A process pool whose ``with`` block, left by an exception (Ctrl-C, SIGTERM, an error), ends
    its workers at once and cancels what is queued, instead of waiting for the points they solve."""

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            return super().__exit__(exc_type, exc, tb)
        for process in list((getattr(self, "_processes", None) or {}).values()):
            with contextlib.suppress(Exception):
                process.terminate()
        self.shutdown(wait=False, cancel_futures=True)
        return False


def process_pool(jobs=None):
    """A pool of ``jobs`` local worker processes (spawned; BLAS threads capped at cores / jobs) that
    die with this process.

    Every worker has a watchdog thread that exits it within WATCHDOG_INTERVAL_S of the parent's
    end.  (Not the kernel's parent-death signal: it is tied to the thread that starts a worker, and
    the pool starts workers on submit, from any thread: make_all's figure threads did, and their
    end killed the workers they had started.)
    """
    jobs = jobs or os.cpu_count() or 1
    threads = max(1, (os.cpu_count() or 1) // jobs)
    return _Pool(
        max_workers=jobs,
        mp_context=multiprocessing.get_context("spawn"),
        initializer=_init_worker,
        initargs=(threads, os.getpid()),
    )
