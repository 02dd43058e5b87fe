"""The ``skroll`` command: ``skroll {static,roll,sweep,calibrate} ...``; argparse lives only in this package."""

import argparse

from . import calibrate, solve, sweep

#: command -> (module with add_arguments(parser) and run(args, parser) -> exit code, help, description)
COMMANDS = {
    "static": (solve, "static footprint of the immovable tire pressed on the drum", None),
    "roll": (solve, "free steady rolling on the drum: contact, rolling resistance, heat source", None),
    "sweep": (sweep, "solve a scene at every point of a product of field values", sweep.DESCRIPTION),
    "calibrate": (calibrate, "fit rubber parameters to a rolling-resistance target", calibrate.DESCRIPTION),
}


def main(argv=None):
    """Run ``skroll`` on argv (default ``sys.argv[1:]``); returns the exit code."""
    parser = argparse.ArgumentParser(prog="skroll", description="Steady rolling contact of solid-rubber tires.")
    sub = parser.add_subparsers(dest="command", required=True)
    parsers = {}
    for name, (module, help_text, description) in COMMANDS.items():
        parsers[name] = sub.add_parser(name, help=help_text, description=description)
        module.add_arguments(parsers[name])
    args = parser.parse_args(argv)
    return COMMANDS[args.command][0].run(args, parsers[args.command])
