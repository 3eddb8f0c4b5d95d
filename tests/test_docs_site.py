"""The documentation site's configuration: every page, notebook and API package is in it."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def site():
    pytest.importorskip("mkdocs")
    pytest.importorskip("mkdocs_jupyter")
    import importlib.util

    from mkdocs.config import load_config
    from mkdocs.structure.files import get_files

    spec = importlib.util.spec_from_file_location("mkdocs_hooks", ROOT / "mkdocs_hooks.py")
    hooks = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(hooks)
    config = load_config(str(ROOT / "mkdocs.yml"))
    files = hooks.on_files(get_files(config), config)
    return config, files


def test_every_docs_page_and_notebook_is_in_the_site(site):
    config, files = site
    sources = {file.src_uri for file in files}
    assert not config["nav"]  # the navigation is built from the files: new pages need no edit
    for page in (ROOT / "docs").glob("*.md"):
        assert page.name in sources
    for notebook in (ROOT / "notebooks").glob("*.ipynb"):
        assert f"notebooks/{notebook.name}" in sources


def test_the_api_reference_covers_every_public_package():
    text = " ".join(path.read_text() for path in (ROOT / "docs" / "reference").glob("*.md"))
    for package in ("plant", "guidance", "guidance.paths", "allocation", "sim", "viz",
                    "errors"):
        assert f"::: varact.{package}\n" in text


def test_the_docs_extra_has_what_mkdocs_yml_uses():
    try:
        import tomllib
    except ImportError:  # Python 3.10
        import tomli as tomllib

    extra = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"][
        "optional-dependencies"]["docs"]
    names = {item.split(">")[0].split("=")[0] for item in extra}
    assert {"mkdocs", "mkdocs-material", "mkdocstrings-python", "mkdocs-jupyter"} <= names
    ci = (ROOT / ".ci" / "run").read_text()
    assert "pip install -e '.[docs]'" in ci and "mkdocs build --strict" in ci
