site_name: tether-rl
site_description: Damping the librations of a tethered satellite by reeling its tether in and out
docs_dir: docs
site_dir: site
strict: true

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The environment: env.md
  - Physics and its checks: physics.md
  - The yo-yo law: yoyo.md
  - Training, evaluation, benchmark: training.md
  - Results: results.md
  - The limit (optimal control): optimal.md
  - Sensing: sensing.md
  - The elastic tether: elastic.md
  - Reliability: reliability.md
  - Architecture: architecture.md
  - API reference: api.md
  - Experiment log: experiment-log.md

# Every results table between "<!-- generated: NAME -->" markers is rendered from its data file in docs/data/
# at build time (docs/hooks/results_tables.py); tests/docs/test_results_pages.py checks the committed text.
hooks:
  - docs/hooks/results_tables.py

exclude_docs: |
  hooks/
  data/**/*.md

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - toc.follow

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.details

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2
