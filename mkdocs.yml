site_name: hybrid — hybrid automata in Python
site_description: Declare, simulate and verify hybrid automata; the reactive navigation architecture of the reference paper.
docs_dir: docs
theme:
  name: mkdocs
nav:
  - Getting started: index.md
  - Tutorial (an executed notebook): tutorial.md
  - Modelling language: dsl.md
  - Semantics and simulator options: semantics.md
  - Model library: models.md
  - Navigation (the paper): navigation.md
  - Navigation beyond the paper: navigation_beyond.md
  - Verification: verification.md
  - Performance: performance.md
  - API reference: api.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          options:
            show_source: false
            docstring_style: numpy
            show_root_heading: true
            members_order: source
markdown_extensions:
  - tables
  - toc:
      permalink: true
exclude_docs: |
  tutorial.ipynb
  figures/*.py
  scripts/
