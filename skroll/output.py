"""Files a solve writes: ``results.json`` and ``fields.vtu``; the one JSON conversion every writer uses;
the atomic write every file skroll writes goes through; results.json's own checksum; and the
clean-up of the temporary files a killed run left.

Atomic: a file is written under a temporary name in its own directory and renamed into place
(:func:`os.replace`), so a crash, a kill or a full disk leaves either the old complete file or none,
never a truncated one.  A write that fails raises :class:`OutputError` (an :class:`OSError`) naming
the file.  The temporary name is hidden, ``.NAME.PID.HEX.tmp.SUFFIX``: a run killed with SIGKILL
cannot remove it, the next run into the directory does (:func:`remove_dead_temporaries`).

Checksum: results.json ends with ``"checksum": "sha256:<hex>"``, the SHA-256 of the canonical JSON
(sorted keys, no spaces, ASCII) of the rest of its content (:func:`checksum`), so that a reader (a
sweep's resume) can tell a results.json skroll wrote from one altered since.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import re
import secrets
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Callable

    from .result import Result

#: the files of one solve in its output directory (results.json is written last: its presence
#: means the fields.vtu beside it is of the same solve)
RESULT_FILES = ("results.json", "fields.vtu")


class OutputError(OSError):
    """A file or the output directory cannot be written; str() is a one-line message naming it."""

    def __init__(self, message, errno=None):
        super().__init__(message)
        self.message = message
        if errno is not None:
            self.errno = errno

    def __str__(self):
        return self.message


def _reason(err):
    """The short reason of an OSError (its strerror, else its text)."""
    return getattr(err, "strerror", None) or str(err) or type(err).__name__


#: a temporary file of :func:`_temp_name`: group 1 is the pid of the process that made it
_TEMP = re.compile(r"^\..+\.(\d+)\.[0-9a-f]{8}\.tmp(\.[^.]*)?$")
#: the last key of results.json
CHECKSUM_KEY = "checksum"


def pid_alive(pid: int) -> bool:
    """Whether process pid exists on this host (a zombie counts as dead)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    except OverflowError:
        return False
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return True
    return state != "Z"


def _temp_name(path: Path) -> Path:
    """A new temporary name beside path, hidden, keeping path's suffix (meshio picks the format by it)."""
    return path.with_name(f".{path.stem}.{os.getpid()}.{secrets.token_hex(4)}.tmp{path.suffix}")


@contextlib.contextmanager
def _replacing(path: Path):
    """Yield a new temporary path beside path; on a clean exit it replaces path, on any error
    (KeyboardInterrupt too) it is removed and path is untouched; OSError -> OutputError."""
    tmp = _temp_name(path)
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException as err:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        if isinstance(err, OSError) and not isinstance(err, OutputError):
            raise OutputError(f"cannot write {path}: {_reason(err)}", err.errno) from err
        raise


def atomic_write(path: str | os.PathLike, writer: Callable[[Path], object]) -> Path:
    """Write the file path atomically: writer(tmp) writes the file tmp (same directory and suffix as
    path, already created empty), which then replaces path; returns path.

    On any failure of writer (KeyboardInterrupt included) tmp is removed and path is left as it
    was; an OSError becomes :class:`OutputError` ("cannot write PATH: reason").
    """
    path = Path(path)
    with _replacing(path) as tmp:
        # created here (honouring the umask, unlike mkstemp's 0600) so that the name is ours
        os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
        writer(tmp)
        with open(tmp, "rb+") as file:  # on disk before the rename: a power cut cannot leave it empty
            os.fsync(file.fileno())
    return path


@contextlib.contextmanager
def open_atomic(path: str | os.PathLike, newline: str | None = None):
    """``with open_atomic(path, newline="") as file:`` a new UTF-8 text file that replaces path only
    when the block ends without an error (e.g. for :mod:`csv` writers); errors as :func:`atomic_write`."""
    with _replacing(Path(path)) as tmp, open(tmp, "x", encoding="utf-8", newline=newline) as file:
        yield file
        file.flush()
        os.fsync(file.fileno())


def write_text_atomic(path: str | os.PathLike, text: str, newline: str | None = None) -> Path:
    """Write text to path (UTF-8) atomically; returns the path."""
    with open_atomic(path, newline=newline) as file:
        file.write(text)
    return Path(path)


def jsonable(value):
    """JSON-safe copy: numpy scalars and arrays become Python numbers and lists, inf/nan the
    strings "inf"/"nan" (JSON has no such numbers)."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, (np.floating, np.integer)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value


def write_json(path, value, indent=2):
    """Write :func:`jsonable` (value) to path as JSON text ending in a newline, atomically; returns the path."""
    text = json.dumps(jsonable(value), indent=indent) + "\n"  # converted before the file is touched
    return write_text_atomic(path, text)


def checksum(value) -> str:
    """``"sha256:<hex>"`` of the canonical JSON (sorted keys, no spaces, ASCII) of :func:`jsonable`
    (value), its own ``checksum`` key left out."""
    rest = {k: v for k, v in jsonable(value).items() if k != CHECKSUM_KEY}
    text = json.dumps(rest, sort_keys=True, separators=(",", ":"))
    return "sha256:" + hashlib.sha256(text.encode("ascii")).hexdigest()


def results_text(summary) -> str:
    """The text of a results.json: the summary as JSON (indent 2, its order) with its
    :func:`checksum` added as the last key, ending in a newline."""
    body = {k: v for k, v in jsonable(summary).items() if k != CHECKSUM_KEY}
    body[CHECKSUM_KEY] = checksum(body)
    return json.dumps(body, indent=2) + "\n"


def checksum_ok(data) -> bool:
    """Whether data (a parsed results.json) carries the checksum of the rest of its content."""
    return isinstance(data, dict) and data.get(CHECKSUM_KEY) == checksum(data)


def prepare_out_dir(out_dir: str | os.PathLike, outputs=RESULT_FILES) -> Path:
    """Make out_dir ready for a run's files, before the run: created if needed, checked writable
    (a probe file), and the files outputs (names in out_dir; default results.json and fields.vtu)
    of an earlier run removed (a failed run must not leave a previous run's numbers there).
    Returns the directory.

    Raises :class:`OutputError` with a one-line message naming out_dir if it is empty, a regular
    file, cannot be created (a name too long too), or is not writable.
    """
    if str(out_dir) == "":
        raise OutputError("output directory '': empty (give a directory; '.' for the current one)")
    out = Path(out_dir)
    try:
        if out.exists() and not out.is_dir():
            raise OutputError(f"output directory {out}: exists and is not a directory")
        out.mkdir(parents=True, exist_ok=True)
    except OutputError:
        raise
    except OSError as err:
        raise OutputError(f"output directory {out}: cannot be created: {_reason(err)}", err.errno) from err
    probe = _temp_name(out / "probe")
    try:
        os.close(os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
        probe.unlink()
    except OSError as err:
        with contextlib.suppress(OSError):
            probe.unlink(missing_ok=True)
        raise OutputError(f"output directory {out}: not writable: {_reason(err)}", err.errno) from err
    remove_outputs(out, outputs)
    return out


def remove_outputs(out_dir: str | os.PathLike, outputs) -> None:
    """Remove the files outputs (names) of an earlier run from out_dir; OutputError if one cannot be."""
    out = Path(out_dir)
    for name in outputs:
        try:
            (out / name).unlink(missing_ok=True)
        except OSError as err:
            raise OutputError(f"output directory {out}: cannot remove {name}: {_reason(err)}", err.errno) from err


def remove_dead_temporaries(directory: str | os.PathLike, depth: int = 2) -> list[Path]:
    """Remove the temporary files (:func:`_temp_name`) of processes no longer alive from directory
    and its subdirectories down to depth levels; returns what was removed.

    Only for a directory this process holds (a run's lock): the pid in a name is of this host.
    Unreadable directories and files that vanish meanwhile are passed over.
    """
    removed = []
    try:
        entries = list(os.scandir(directory))
    except OSError:
        return removed
    for entry in entries:
        try:
            if entry.is_dir(follow_symlinks=False):
                if depth > 0:
                    removed += remove_dead_temporaries(entry.path, depth - 1)
                continue
        except OSError:
            continue
        match = _TEMP.match(entry.name)
        if match and not pid_alive(int(match.group(1))):
            with contextlib.suppress(OSError):
                os.unlink(entry.path)
                removed.append(Path(entry.path))
    return removed


def write_results(result: Result, out_dir: str | os.PathLike) -> Path:
    """Write ``results.json`` and ``fields.vtu`` into out_dir (created if needed), each atomically;
    returns the directory.

    An earlier results.json is removed first and the new one written last, so a results.json in
    out_dir always belongs to the fields.vtu beside it; it ends with its :func:`checksum`.  Raises
    :class:`OutputError` on a write error (and then leaves no fields.vtu without a results.json).
    """
    from .result import Result  # lazy, as under TYPE_CHECKING above

    if not isinstance(result, Result):
        raise TypeError(
            f"result: expected a skroll result (StaticResult or RollingResult), not {type(result).__name__}"
        )
    if not isinstance(out_dir, str | os.PathLike):
        raise TypeError(f"out_dir: expected a directory path (str or os.PathLike), not {type(out_dir).__name__}")
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / "results.json").unlink(missing_ok=True)
    except OSError as err:
        raise OutputError(f"cannot write into {out}: {_reason(err)}", err.errno) from err
    atomic_write(
        out / "fields.vtu",
        lambda tmp: result.sector.mesh.save(
            str(tmp),
            point_data=result.point_data,
            cell_data={k: [v] for k, v in result.cell_data.items()},
        ),
    )
    try:
        write_text_atomic(out / "results.json", results_text(result.summary))
    except OutputError:  # no fields.vtu without its results.json (a full disk after the larger file)
        with contextlib.suppress(OSError):
            (out / "fields.vtu").unlink()
        raise
    return out
