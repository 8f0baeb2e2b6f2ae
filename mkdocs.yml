# The reference site: `make docs` builds it into site/ with --strict (a broken link or reference
# fails the build). The API pages render the docstrings of segflow, postprocess and continuum
# by static analysis (griffe): nothing is imported, so no engine or MPI library is needed.
site_name: segflow
site_description: Size segregation in dense bidisperse granular flows, DEM and continuum theory side by side
docs_dir: docs
site_dir: site
# pages as case.html, not case/index.html: the site works opened from disk (file://)
use_directory_urls: false
# the hook is code, not a page
exclude_docs: |
  hooks.py
hooks:
  - docs/hooks.py
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: [.]
      check_paths: true
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            show_submodules: true
            members_order: source
            show_source: false
            show_root_heading: true
            heading_level: 2
            docstring_style: sphinx
            merge_init_into_class: true
validation:
  # a page missing from nav fails the strict build, so every page is reachable
  nav:
    omitted_files: warn
    not_found: warn
  links:
    absolute_links: warn
    unrecognized_links: warn
    anchors: warn
nav:
  - Home: index.md
  - Using segflow:
      - install.md
      - case.md
      - writing-cases.md
      - cells.md
      - engines.md
      - running.md
      - cost.md
      - coarse-graining.md
      - contract.md
      - continuum.md
      - campaign.md
      - cluster.md
      - Validation:
          - validation.md
          - validation/README.md
          - validation/claims.md
      - performance.md
      - references.md
  - architecture.md
  - API reference:
      - api/segflow.md
      - api/postprocess.md
      - api/continuum.md
