"""``varact list``: what this installation offers."""

from __future__ import annotations

import argparse
from pathlib import Path

from varact.commands._common import bundled_scenarios, library_scenario_files


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``list`` sub-command."""
    subparsers.add_parser("list", help="allocators, QP backends, presets, scenarios",
                          description="List the allocators, the installed QP backends, the "
                          "vehicle presets, the example scenarios and the scenario library. "
                          "Every scenario listed runs by name: varact run NAME, varact "
                          "compare NAME.")


def _describe(path: Path) -> str:
    """The scenario's description, or why it does not load (a broken file is not fatal)."""
    from varact.sim import load_scenario

    try:
        return load_scenario(path).description
    except Exception as error:  # noqa: BLE001 - reported, not raised
        return f"(does not load: {error})"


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
    examples = bundled_scenarios()
    library = {name: path for name, path in library_scenario_files().items()
               if name not in examples}
    for heading, found in (("example scenarios", examples),
                           ("scenario library (varact compare --all runs them all)", library)):
        print(f"{heading}:")
        for name, path in found.items():
            print(f"  {name:28s} {_describe(path)}")
    print("run one by name: varact run NAME; the documented template of every key: "
          "examples/schema.toml")
    return 0
