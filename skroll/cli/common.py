"""Pieces the ``skroll`` subcommands share: the scene and --out arguments, the exit codes, the error
exit, and the output policy every command follows (:func:`held`)."""

import argparse
import contextlib
import os
import signal
import stat
import sys
import threading

from ..output import OutputError, prepare_out_dir, remove_outputs

# The exit codes of every skroll command (the table in README.md, "Exit codes").
EXIT_OK = 0  #: done; for static/roll: written and converged
EXIT_FAILED = 1  #: a solve or a sweep point failed (no result), or an input file is missing
EXIT_USAGE = 2  #: bad input: scene, scene file, option, or a scene outside the model's scope
EXIT_NOT_CONVERGED = 3  #: static/roll: written, but marked "converged": false (keep_unconverged)
EXIT_WRITE = 4  #: an output cannot be written: bad --out, no space, no permission, read-only
EXIT_INTERNAL = 5  #: an unexpected error inside skroll (a bug): "internal error (Type: message)"
EXIT_UNTRUSTED = 6  #: static/roll: written and converged, but not trusted (quality checks; --accept-untrusted: 0)
EXIT_TOO_LARGE = 7  #: the mesh is too large for this machine's memory (refused before meshing; --force)
EXIT_HANGUP = 129  #: SIGHUP (128 + 1): "skroll: hung up (SIGHUP)", no partial files, the lock removed
EXIT_INTERRUPTED = 130  #: Ctrl-C (SIGINT): "skroll: interrupted", no partial files
EXIT_TERMINATED = 143  #: SIGTERM (128 + 15): "skroll: terminated (SIGTERM)", no partial files, the lock removed

#: a signal handled like SIGINT -> (its exit code, the line on stderr after "skroll: ")
SIGNALS = {
    signal.SIGTERM: (EXIT_TERMINATED, "terminated (SIGTERM)"),
    signal.SIGHUP: (EXIT_HANGUP, "hung up (SIGHUP)"),
}


class Terminated(BaseException):
    """SIGTERM or SIGHUP arrived: raised in the main thread, as KeyboardInterrupt is for SIGINT, so
    that the same clean-up runs (temporary files removed, the output lock released).  Not an
    Exception: a sweep that records a failed point and goes on does not catch it."""

    def __init__(self, signum):
        super().__init__(signum)
        self.signum = signum


@contextlib.contextmanager
def signals_raised():
    """For the ``with`` block, SIGTERM and SIGHUP raise :class:`Terminated` (once: a second one is
    ignored while the clean-up runs).  A signal already ignored (``nohup``) stays ignored; outside
    the main thread nothing changes.  The previous handlers are restored at the end."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        for other in SIGNALS:
            signal.signal(other, signal.SIG_IGN)
        raise Terminated(signum)

    previous = {s: signal.getsignal(s) for s in SIGNALS}
    for s, old in previous.items():
        if old is not signal.SIG_IGN:
            signal.signal(s, handler)
    try:
        yield
    finally:
        for s, old in previous.items():
            signal.signal(s, old if old is not None else signal.SIG_DFL)


def add_scene_arguments(parser, base=False):
    """The positional scene file and the repeatable ``--set`` (into ``args.scene``, ``args.overrides``)."""
    what = "base scene" if base else "scene"
    parser.add_argument("scene", nargs="?", help=f"{what} TOML file (default: the paper's scene)")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override one field of the base scene (repeatable)"
        if base
        else "override one scene field (repeatable), e.g. --set drum.radius=inf",
    )


class _Quiet:
    """A text stream (stdout, stderr) that a closed pipe (``skroll roll | head -c0``) or a full device
    (``> /dev/full``) silences instead of failing: at the first OSError of a write or a flush its file
    descriptor is pointed at os.devnull (what the Python docs advise after EPIPE, so that the flush at
    exit cannot fail either) and what follows is dropped.  The run goes on and keeps its exit code."""

    def __init__(self, stream):
        self._stream = stream
        self.broken = False

    def write(self, text):
        if not self.broken:
            try:
                return self._stream.write(text)
            except OSError:
                self._silence()
        return len(text)

    def flush(self):
        if not self.broken:
            try:
                self._stream.flush()
            except OSError:
                self._silence()

    def _silence(self):
        self.broken = True
        with contextlib.suppress(Exception):  # a stream without a file descriptor (a test's) is dropped only
            fd = self._stream.fileno()
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, fd)
            os.close(devnull)

    def __getattr__(self, name):
        return getattr(self._stream, name)


@contextlib.contextmanager
def quiet_streams():
    """sys.stdout and sys.stderr as :class:`_Quiet` streams for the ``with`` block, flushed at its
    end (so that a pipe closed early fails here, not in the interpreter's exit), then restored."""
    saved = sys.stdout, sys.stderr
    sys.stdout, sys.stderr = _Quiet(sys.stdout), _Quiet(sys.stderr)
    try:
        yield
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        sys.stdout, sys.stderr = saved


def out_dir_value(text):
    """``--out``: a directory; the empty string (which would mean the current directory) refused."""
    if text == "":
        raise argparse.ArgumentTypeError("empty: give a directory ('.' for the current one)")
    if text == "~" or text.startswith(("~/", "~" + os.sep)) or (text.startswith("~") and "/" not in text):
        raise argparse.ArgumentTypeError(
            f"'{text}': a '~' the shell did not expand (it was quoted, or followed '='): write $HOME or the full "
            "path (./~ for a directory named ~)"
        )
    return text


#: what a scene path that is not a regular file is, by its st_mode
_NOT_REGULAR = (
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def read_scene(path, overrides=()):
    """:func:`skroll.scene.load_scene` (path, overrides), after refusing (SceneError) a path that is
    not a regular file before anything opens it: a FIFO would block the read, a device never end."""
    from ..scene import SceneError, load_scene

    kind = not_regular(path) if path is not None else None
    if kind is not None:
        raise SceneError(f"scene file {path}: is {kind}, not a regular file (a TOML file)")
    return load_scene(path, overrides)


def not_regular(path):
    """What path is if it exists and is not a regular file ("a FIFO (named pipe)", ...), else None
    (a regular file, or missing or unreadable: its reader says which)."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return None
    if stat.S_ISREG(mode):
        return None
    return next((what for test, what in _NOT_REGULAR if test(mode)), "of another kind")


def held(prog, out, outputs, command, action):
    """action(directory) -> its exit code, run under the output policy of every command: out made
    and checked writable, its lock held for the run (``skroll.studies.processes.output_lock``: the
    temporary files of dead runs removed), the command's own earlier outputs (names) removed before
    it solves.  An out that cannot be used exits 4, one in use by another run 2; what action raises
    goes on up (the lock released)."""
    from ..studies.processes import OutputBusy, output_lock

    with contextlib.ExitStack() as stack:
        try:
            directory = prepare_out_dir(out, outputs=())
            stack.enter_context(output_lock(directory, command))
            remove_outputs(directory, outputs)
        except OutputBusy as err:
            return fail(prog, err, EXIT_USAGE)
        except OutputError as err:
            return fail(prog, err, EXIT_WRITE)
        except OSError as err:  # the lock file itself
            return fail(prog, OutputError(f"output directory {out}: cannot lock it: {err.strerror or err}"), EXIT_WRITE)
        return action(directory)


def fail(prog, err, code):
    """Print ``prog: error: err`` to stderr; return the exit code."""
    print(f"{prog}: error: {err}", file=sys.stderr)
    return code


def guarded(prog, action, usage_errors):
    """action() -> its exit code; an error of usage_errors (bad input) exits 2, a write error
    (:class:`OutputError`) 4, another OSError (an input file) 1."""
    from ..checks.size import SizeError

    try:
        return action()
    except SizeError as err:
        return fail(prog, err, EXIT_TOO_LARGE)
    except usage_errors as err:
        return fail(prog, err, EXIT_USAGE)
    except OutputError as err:
        return fail(prog, err, EXIT_WRITE)
    except OSError as err:
        return fail(prog, err, EXIT_FAILED)


def solved(prog, action):
    """(action(), None), or (None, exit code) after the one-line error of a failed solve: too large 7,
    bad input 2, a failed solve or missing file 1 (with the last iterations of its history)."""
    from ..checks.size import SizeError
    from ..scene import SceneError

    try:
        return action(), None
    except SizeError as err:
        return None, fail(prog, err, EXIT_TOO_LARGE)
    except SceneError as err:
        return None, fail(prog, err, EXIT_USAGE)
    except (FileNotFoundError, RuntimeError) as err:
        fail(prog, err, EXIT_FAILED)
        for h in getattr(err, "history", [])[-5:]:
            line = ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in h.items())
            print("  " + line, file=sys.stderr)
        return None, EXIT_FAILED
