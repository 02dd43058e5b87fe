"""The ``skroll`` command: ``skroll {static,roll,sweep,curve,calibrate,heat} ...``; argparse lives only in this package.

Every error ends with one line on stderr and an exit code of :mod:`skroll.cli.common` (the table
in README.md): the commands report their own errors; what still reaches :func:`main` is a write
error (4), Ctrl-C (``skroll: interrupted``, 130), SIGTERM (``skroll: terminated (SIGTERM)``, 143),
SIGHUP (``skroll: hung up (SIGHUP)``, 129) or an unexpected exception, reported as
``skroll: error: internal error (Type: message)`` (5; ``SKROLL_TRACEBACK=1`` shows the traceback).
A stdout or stderr that cannot be written (a closed pipe, a full device) is silenced, not an error:
the run ends as it would have, with its own exit code.
"""

import argparse
import os
import sys

from ..output import OutputError
from . import calibrate, curve, heat, solve, sweep
from .common import (
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    EXIT_WRITE,
    SIGNALS,
    Terminated,
    fail,
    quiet_streams,
    signals_raised,
)

#: command -> (module with add_arguments(parser) and run(args, parser) -> exit code, help, description)
COMMANDS = {
    "static": (solve, "static footprint of the immovable tire pressed on the drum", None),
    "roll": (solve, "free steady rolling: contact, rolling resistance, heat source", None),
    "sweep": (sweep, "solve a scene at every point of a product of field values", sweep.DESCRIPTION),
    "curve": (curve, "characteristic curve: F2(slip ratio) or F3, M_z(slip angle)", curve.DESCRIPTION),
    "calibrate": (calibrate, "fit rubber parameters to a rolling-resistance target", calibrate.DESCRIPTION),
    "heat": (heat, "self-heating: section temperature, hot rolling resistance", heat.DESCRIPTION),
}

EPILOG = """exit codes (README.md, "Exit codes"):
  0 done    1 failed solve or missing file    2 bad input    3 written but not converged
  4 output cannot be written    5 internal error    6 untrusted result    7 too large for this machine
  130 interrupted    143 terminated (SIGTERM)    129 hung up (SIGHUP)"""


def _formatter(prog):
    """One line per command in --help; the exit-code epilog as written."""
    return argparse.RawDescriptionHelpFormatter(prog, max_help_position=16)


def _internal(err):
    """The one-line account of an unexpected exception."""
    text = " ".join(str(err).split()) or ("out of memory" if isinstance(err, MemoryError) else "no message")
    return f"internal error ({type(err).__name__}: {text})"


def traceback_wanted():
    """SKROLL_TRACEBACK set to anything but "", "0", "false", "no" or "off" (any case): SKROLL_TRACEBACK=0
    means no traceback, as a user who sets it to switch it off expects."""
    return os.environ.get("SKROLL_TRACEBACK", "").strip().lower() not in ("", "0", "false", "no", "off")


def main(argv=None):
    """Run ``skroll`` on argv (default ``sys.argv[1:]``); returns the exit code."""
    with quiet_streams():
        return _main(argv)


def _main(argv):
    parser = argparse.ArgumentParser(
        prog="skroll",
        description="Steady rolling contact of solid-rubber tires.",
        epilog=EPILOG,
        formatter_class=_formatter,
    )
    sub = parser.add_subparsers(dest="command", required=True, title="commands")
    parsers = {}
    for name, (module, help_text, description) in COMMANDS.items():
        parsers[name] = sub.add_parser(
            name, help=help_text, description=description, epilog=EPILOG, formatter_class=_formatter
        )
        module.add_arguments(parsers[name])
    args = parser.parse_args(argv)
    try:
        with signals_raised():
            return COMMANDS[args.command][0].run(args, parsers[args.command])
    except KeyboardInterrupt:
        print("skroll: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Terminated as err:
        code, text = SIGNALS[err.signum]
        print(f"skroll: {text}", file=sys.stderr)
        return code
    except OutputError as err:
        return fail("skroll", err, EXIT_WRITE)
    except Exception as err:
        if traceback_wanted():
            raise
        return fail("skroll", _internal(err), EXIT_INTERNAL)
