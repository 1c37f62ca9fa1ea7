"""``gozone`` subcommands of this topic; registered by :func:`gozone_runtime.cli.build_parser`.

Each command is a function ``cmd_NAME(args, out) -> int`` (exit code) and may raise
:class:`gozone_runtime.cli.UsageError` for bad input (exit 2).
"""

from __future__ import annotations


def register(sub) -> None:
    """Add this module's subcommands to the ``gozone`` parser's subparsers ``sub``."""
