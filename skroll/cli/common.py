"""Pieces the ``skroll`` subcommands share: the scene arguments and the error exit."""

import sys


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
    """action() -> its exit code; an error of usage_errors (bad input) exits 2, an OSError (a file) 1."""
    try:
        return action()
    except usage_errors as err:
        return fail(prog, err, 2)
    except OSError as err:
        return fail(prog, err, 1)
