"""MkDocs hooks of the varact documentation site (see ``mkdocs.yml``).

The notebooks live in ``notebooks/`` (the test suite executes them there); this hook adds
them to the site, rendered without being executed, under ``notebooks/``. Every
``docs/*.md`` page is found by MkDocs itself (the navigation is built from the files, each
page titled by its first heading), so a new page needs no configuration; the API reference
pages are ``docs/reference/*.md``.
"""

from __future__ import annotations

from pathlib import Path

from mkdocs.plugins import event_priority
from mkdocs.structure.files import File, Files

ROOT = Path(__file__).parent
#: navigation section titles that the folder names do not spell well
SECTION_TITLES = {"Reference": "API reference"}
NOTEBOOKS = ROOT / "notebooks"


@event_priority(100)  # before mkdocs-jupyter turns notebooks into pages
def on_files(files: Files, config) -> Files:
    """Add ``notebooks/*.ipynb`` to the documentation files."""
    for notebook in sorted(NOTEBOOKS.glob("*.ipynb")):
        files.append(File(f"notebooks/{notebook.name}", str(ROOT), config["site_dir"],
                          config["use_directory_urls"]))
    return files


def on_nav(nav, config, files):
    """Give the sections their titles (the navigation itself is built from the files)."""
    for item in nav.items:
        if getattr(item, "is_section", False) and item.title in SECTION_TITLES:
            item.title = SECTION_TITLES[item.title]
    return nav
