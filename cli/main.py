"""The ``gozone`` parser and entry point: each family of commands registers itself.

The families (:mod:`cli.mission`, :mod:`cli.flight`, :mod:`cli.survey`, :mod:`cli.campaign`)
share :mod:`cli.common` and never import this module.
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import Callable, Optional, Sequence

from . import campaign, flight, mission, survey
from .help import describe
from .common import (EXIT_INTERNAL, EXIT_LIMIT, EXIT_OK, EXIT_USAGE, Output, Parser, UsageError,
                     check_outputs, interrupted_code, print_error, program_version, silence_stdout)

__all__ = ["main", "build_parser"]


def build_parser():
    p = Parser(prog="gozone", description="Go-Zone: mission reasoning and supervision for "
               "AUVs that navigate by stable cycles.")
    p.add_argument("--version", action="version", version=f"gozone {program_version()}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    for family in (mission, flight, survey, campaign):
        family.register(sub)
    describe(sub)
    p.epilog = ("'gozone COMMAND --help' says what a command does, what MISSION and QUERY are, "
                "and its exit codes. Exit codes: 0 success; 1 a negative answer; 2 bad input or "
                "usage; 3 a resource limit reached; 4 an internal error.")
    return p


def _command_parser(parser, args):
    """The subparser that parsed ``args`` (the top-level parser when there is none)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return action.choices.get(getattr(args, "command", None), parser)
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run the command line; returns the exit code (the console script exits with it)."""
    from reasoning.errors import GozoneError, LimitExceeded

    argv = list(sys.argv[1:] if argv is None else argv)
    out = Output(sys.stdout)
    wants_json = "--json" in argv
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        run: Optional[Callable] = getattr(args, "run", None)
        if run is None:  # bare `gozone`: the usage and the commands, on stderr
            sys.stderr.write(parser.format_help())
            sys.stderr.write("gozone: error: a command is needed\n")
            return EXIT_USAGE
        check_outputs(args, _command_parser(parser, args))
        args.argv = argv  # what was typed: a command may show how to run it again
        code = run(args, out)
    except UsageError as exc:
        code = print_error(out, wants_json, str(exc), EXIT_USAGE)
    except LimitExceeded as exc:  # a plan longer than --max-steps
        code = print_error(out, wants_json, str(exc), EXIT_LIMIT)
    except GozoneError as exc:
        code = print_error(out, wants_json, str(exc), EXIT_USAGE)
    except ValueError as exc:  # the lower layers' input errors: bathymetry, journal
        if type(exc).__name__ not in ("BathymetryError", "JournalError", "BagError",
                                      "FaultError", "ParamsError", "IdentificationError",
                                      "UnrunnableNet", "MissionNetError"):
            if os.environ.get("GOZONE_DEBUG"):
                raise
            code = print_error(out, wants_json, f"internal error: ValueError: {exc} "
                          "(GOZONE_DEBUG=1 shows the traceback)", EXIT_INTERNAL)
        else:
            code = print_error(out, wants_json, str(exc), EXIT_USAGE)
    except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM where a command turns it into this
        sys.stderr.write("gozone: interrupted\n")
        code = interrupted_code(exc)
    except SystemExit as exc:  # --help and --version
        code = exc.code if isinstance(exc.code, int) else EXIT_OK
    except Exception as exc:  # a bug: still one line, unless debugging
        if os.environ.get("GOZONE_DEBUG"):
            raise
        code = print_error(out, wants_json, f"internal error: {type(exc).__name__}: {exc} "
                      "(GOZONE_DEBUG=1 shows the traceback)", EXIT_INTERNAL)
    try:
        sys.stdout.flush()
    except BrokenPipeError:  # `gozone simulate ... | head -1`: the code stays the command's
        silence_stdout()
    return code


def console() -> None:  # pragma: no cover - entry point wrapper
    sys.exit(main())


if __name__ == "__main__":  # pragma: no cover
    console()
