# The varact documentation site: `pip install -e '.[docs]' && mkdocs build --strict`
# (output in site/). The navigation is built from the files: every docs/*.md page is picked
# up by itself (its first heading is its title), the notebooks and the scenario schema are
# added by mkdocs_hooks.py, and the API reference is generated from the docstrings.
site_name: varact
site_description: Path following of planar marine robots whose actuation changes during a mission
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy

hooks:
  - mkdocs_hooks.py

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

extra_javascript:
  - https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
            heading_level: 2
            merge_init_into_class: true
            show_signature_annotations: true
            separate_signature: true
  - mkdocs-jupyter:
      execute: false
      include_source: true
      ignore_h1_titles: false
