"""The ``varact`` command.

Sub-commands are added by the parts of the library that provide them; each lives in its own
module and exposes ``add_parser(subparsers)`` and a ``run(args) -> int`` function.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

__all__ = ["build_parser", "check_common_options", "main"]

#: sub-command name -> module providing ``add_parser`` and ``run``.
COMMANDS: dict[str, str] = {
    "run": "varact.commands.run",
    "compare": "varact.commands.compare",
    "list": "varact.commands.listing",
    "demo": "varact.commands.demo",
    "bench": "varact.bench",
    "degrade": "varact.commands.degrade",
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


def check_common_options(args: argparse.Namespace) -> None:
    """Check the options several commands share, before any command runs.

    ``--duration`` must be a finite number > 0 (0 is not "the default"); a single
    ``--allocator`` must be registered (a misspelt name gets suggestions). ``--allocators``
    is checked while parsing (:func:`varact.commands._common.add_allocators_argument`).

    Raises
    ------
    ValidationError
        Naming the option, what it expects and what it got.
    """
    from varact.commands._common import check_duration, did_you_mean

    if getattr(args, "duration", None) is not None:
        check_duration(args.duration)
    allocator = getattr(args, "allocator", None)
    if isinstance(allocator, str):
        from varact import allocation
        from varact.errors import ValidationError

        known = allocation.available()
        if allocator not in known:
            raise ValidationError("--allocator", "one of the known allocators ("
                                  + ", ".join(known) + ")", allocator,
                                  did_you_mean(allocator, known).strip() or None)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``varact`` console script; returns the exit status."""
    from varact.commands._common import fail
    from varact.errors import ValidationError

    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    try:
        check_common_options(args)
    except ValidationError as error:
        return fail(str(error))
    module = importlib.import_module(COMMANDS[args.command])
    return int(module.run(args) or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
