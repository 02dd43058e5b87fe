"""Pieces the ``skroll`` subcommands share: the scene arguments, the exit codes and the error exit."""

import sys

from ..output import OutputError

# The exit codes of every skroll command (the table in README.md, "Exit codes").
EXIT_OK = 0  #: done; for static/roll: written and converged
EXIT_FAILED = 1  #: a solve or a sweep point failed (no result), or an input file is missing
EXIT_USAGE = 2  #: bad input: scene, scene file, option, or a scene outside the model's scope
EXIT_NOT_CONVERGED = 3  #: static/roll: written, but marked "converged": false (keep_unconverged)
EXIT_WRITE = 4  #: an output cannot be written: bad --out, no space, no permission, read-only
EXIT_INTERNAL = 5  #: an unexpected error inside skroll (a bug): "internal error (Type: message)"
EXIT_UNTRUSTED = 6  #: static/roll: written and converged, but not trusted (quality checks; --accept-untrusted: 0)
EXIT_TOO_LARGE = 7  #: the mesh is too large for this machine's memory (refused before meshing; --force)
EXIT_INTERRUPTED = 130  #: Ctrl-C (SIGINT): "skroll: interrupted", no partial files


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
