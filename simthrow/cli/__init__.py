"""Command-line interface: ``simthrow COMMAND ...``.

Each subcommand lives in its own module of this package, with ``add_parser(subparsers)`` and a
``run(args) -> int``. ``main`` parses, calls the library, prints, and returns an exit code: 0 on
success, 2 on bad input or an impossible request (one line on stderr, no traceback).
"""

from __future__ import annotations

import importlib
import sys

from simthrow.cli.common import ArgumentParser, CliError
from simthrow.cli.notices import compile_notice
from simthrow.errors import SimthrowError

SUBCOMMANDS = ("rsop", "ktop", "validate", "aim", "reach", "robustness", "plan", "replay", "experiment", "design")
"""Modules of simthrow.cli that define a subcommand, in help order."""


def build_parser() -> ArgumentParser:
    parser = ArgumentParser(prog="simthrow", description="Maximal-distance robot throwing: optimise, "
                            "plan, simulate and render throws of serial hinge arms.")
    from simthrow import __version__

    parser.add_argument("--version", action="version", version=f"simthrow {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=ArgumentParser)
    sub.required = True
    for name in SUBCOMMANDS:
        importlib.import_module(f"{__name__}.{name}").add_parser(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # usage error (already printed as one line) or --help
        return int(exc.code or 0)
    try:
        with compile_notice():  # one line on stderr while numba compiles the kernels on a first run
            return int(args.run(args) or 0)
    except CliError as exc:
        print(f"simthrow: error: {exc}", file=sys.stderr)
        return 2
    except SimthrowError as exc:
        print(f"simthrow: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into a command that stopped reading (e.g. head)
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        print("simthrow: interrupted", file=sys.stderr)
        return 130
