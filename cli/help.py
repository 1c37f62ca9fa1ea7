"""What every command's ``--help`` page says: what the command does, what MISSION and QUERY
are, the query grammar in brief, and its exit codes.

:func:`describe` fills each subparser once the families have registered them, so a command
registered without a description still gets one (its one-line ``help``), and every page
explains its positional arguments the same way. DESIGN sections 2, 4 and 8.
"""

from __future__ import annotations

import argparse
import textwrap

__all__ = ["MISSION", "QUERY", "EXIT_CODES", "describe"]

WIDTH = 78

MISSION = ("MISSION is a mission file, YAML format 1 (docs/missions.md): the zones, the cycles "
           "of legs (hold a heading until an isobath or a time), the transitions between "
           "cycles, the start zone and optionally the bathymetry; examples/ty_colo.yaml is "
           "one, and `gozone discover` writes others from a survey.")

QUERY = textwrap.dedent("""\
    QUERY says where to go, quoted as one argument (keywords in any case, zone and cycle
    names as written in MISSION):
      [from ZONE] GOAL [then GOAL ...] [avoiding ITEM[, ITEM ...]]
      GOAL: reach ZONE | reach cycle CYCLE | visit ITEM[, ITEM ...] | visit all
            | loop CYCLE N times | survey all [N times]
      ITEM: ZONE | cycle CYCLE
    e.g. 'reach c2', 'loop small_l 2 times then reach b2', 'survey all avoiding b1'.""")

_COMMON = {2: "bad input or usage: one line `gozone: error: ...` on stderr",
           4: "an internal error (GOZONE_DEBUG=1 shows the traceback)"}

#: per command: its exit codes beside 2 and 4
EXIT_CODES = {
    "check": {0: "a valid mission (with --strict: and no warnings)",
              1: "--strict and warnings"},
    "compile": {0: "the Prolog written"},
    "query": {0: "a plan", 1: "no route", 3: "a plan longer than --max-steps"},
    "net": {0: "the net built (and written)", 1: "no route", 3: "a plan longer than --max-steps"},
    "validate": {0: "sound", 1: "defects found (or no route)",
                 3: "incomplete: --max-states, --max-memory or --max-steps reached"},
    "simulate": {0: "the mission done", 1: "aborted or grounded, no route, or a net with "
                 "defects refused", 3: "a plan longer than --max-steps"},
    "run": {0: "the mission done", 1: "aborted, no route, or a net with defects refused",
            3: "a plan longer than --max-steps",
            130: "interrupted by Ctrl-C (the journal and how to resume are printed)",
            143: "stopped by SIGTERM (likewise)"},
    "replay": {0: "the same firings as recorded", 1: "differences, or the replay aborted"},
    "watchdog": {0: "stopped by SIGINT or SIGTERM"},
    "discover": {0: "cycles found (and the mission written)", 1: "no stable cycle found"},
    "certify": {0: "every cycle certified", 1: "a cycle not certified"},
    "campaign": {0: "every run flown (whatever its outcome)",
                 1: "no route, or a net with defects refused",
                 2: "bad input or usage, or the scheduler lost mid-campaign (the finished "
                    "rows kept, said partial)",
                 4: "some runs raised an error",
                 130: "interrupted by Ctrl-C (the finished rows and summary kept, partial)",
                 143: "stopped by SIGTERM (likewise)"},
    "identify": {0: "the parameters fitted"},
}


def _paragraphs(*texts: str) -> str:
    out = []
    for text in texts:
        if "\n" in text:  # laid out by hand
            out.append(text)
        else:
            out.append(textwrap.fill(text, WIDTH))
    return "\n\n".join(out)


def exit_text(command: str) -> str:
    codes = {**_COMMON, **EXIT_CODES.get(command, {})}
    lines = ["exit codes:"]
    for code in sorted(codes):
        lines.append(textwrap.fill(codes[code], WIDTH, initial_indent=f"  {code:<4} ",
                                   subsequent_indent=" " * 7))
    return "\n".join(lines)


def describe(subparsers: argparse._SubParsersAction) -> None:
    """Give each command's help page its description, MISSION and QUERY paragraphs and exit
    codes (keeping a description its family wrote)."""
    summaries = {a.dest: a.help for a in subparsers._choices_actions}
    for name, parser in subparsers.choices.items():
        metavars = {a.metavar for a in parser._actions if not a.option_strings}
        summary = parser.description or summaries.get(name) or ""
        if summary and summary[0].islower():
            summary = summary[0].upper() + summary[1:]
        if summary and not summary.endswith("."):
            summary += "."
        texts = [summary] if summary else []
        if "MISSION" in metavars:
            texts.append(MISSION)
        if "QUERY" in metavars:
            texts.append(QUERY)
        parser.description = _paragraphs(*texts)
        parser.epilog = exit_text(name)
        parser.formatter_class = argparse.RawDescriptionHelpFormatter
