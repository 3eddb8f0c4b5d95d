"""``varact list``: what this installation offers."""

from __future__ import annotations

import argparse

from varact.commands._common import bundled_scenarios


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``list`` sub-command."""
    subparsers.add_parser("list", help="allocators, QP backends, presets, bundled scenarios",
                          description="List allocators, installed QP backends, vehicle "
                          "presets and the bundled example scenarios.")


def run(args: argparse.Namespace) -> int:
    """Print the lists."""
    from varact import allocation
    from varact.plant import PRESETS

    print("allocators:   " + ", ".join(allocation.available()))
    from varact.allocation.backends import backend_facts

    facts = backend_facts()
    print("QP backends:  " + ", ".join(f.name for f in facts))
    for f in facts:  # exact (active set) or approximate (checked, quadprog when rejected)
        print(f"  {f.describe()}")
    print("presets:      " + ", ".join(PRESETS))
    print("scenarios:")
    for name, path in bundled_scenarios().items():
        description = ""
        try:
            from varact.sim import load_scenario

            description = load_scenario(path).description
        except Exception as error:  # a broken bundled file is reported, not fatal
            description = f"(does not load: {error})"
        print(f"  {name:28s} {description}")
    return 0
