"""The ``varact`` command.

Sub-commands are added by the parts of the library that provide them; each lives in its own
module and exposes ``add_parser(subparsers)`` and a ``run(args) -> int`` function.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

__all__ = ["build_parser", "main"]

#: sub-command name -> module providing ``add_parser`` and ``run``.
COMMANDS: dict[str, str] = {
    "run": "varact.commands.run",
    "compare": "varact.commands.compare",
    "list": "varact.commands.listing",
    "demo": "varact.commands.demo",
    "bench": "varact.bench",
    "sweep": "varact.commands.sweep",
}


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser with every available sub-command."""
    parser = argparse.ArgumentParser(
        prog="varact",
        description=(
            "Path following of marine robots whose actuation changes during a mission: "
            "run scenarios, compare allocators, benchmark."
        ),
    )
    from varact import __version__

    parser.add_argument("--version", action="version", version=f"varact {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, module_name in COMMANDS.items():
        module = importlib.import_module(module_name)
        module.add_parser(subparsers)
        del name
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``varact`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    module = importlib.import_module(COMMANDS[args.command])
    return int(module.run(args) or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
