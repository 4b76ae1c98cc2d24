# The documentation site: `make docs` builds it into site/ (ignored) in strict mode.
site_name: heli2dof
site_description: Disturbance-observer-based RBF-NN control of a 2-DOF helicopter (Zhao et al., IEEE TSMC 2025)
repo_name: heli2dof
docs_dir: docs
site_dir: site
strict: true
# Pages generated at build time (CLI, scenario keys, result columns, API, layers, equations)
# come from tools/docs_hooks.py, so they cannot drift from the code.
hooks:
  - tools/docs_hooks.py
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
    - search.highlight
markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.details
plugins:
  - search
  - mkdocs-jupyter:
      include: ["tutorials/*.py"]
      # `make docs` (and so CI) executes the tutorials and renders them with their outputs; a cell
      # that raises fails the build. `make test-all` runs them again within a time budget.
      execute: !ENV [HELI2DOF_DOCS_EXECUTE, true]
      allow_errors: false
      include_source: true
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_submodules: false
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            show_if_no_docstring: false
            heading_level: 2
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Tutorials:
      - "1. The paper in ten minutes": tutorials/01_paper_in_ten_minutes.py
      - "2. Bring your own controller": tutorials/02_your_own_controller.py
      - "3. How robust is it": tutorials/03_how_robust.py
      - "4. A gymnasium agent": tutorials/04_gymnasium_agent.py
  - User guides:
      - Scenarios and overrides: guides/scenarios.md
      - The sampled loop and rig realism: guides/sampled-loop.md
      - Your own controller: guides/own-controller.md
      - Comparing controllers: guides/comparisons.md
      - gymnasium: guides/gymnasium.md
      - python-control: guides/python-control.md
      - The MPC: guides/mpc.md
      - Sweeps, laptop and Dask cluster: guides/sweeps.md
      - The rig runtime and the twin: guides/rig.md
  - The science:
      - Readings of the paper: science/readings.md
      - What the literal cases show: science/literal-cases.md
      - Speed and memory: science/speed.md
      - "Report: reproduction": REPRODUCTION.md
      - "Report: comparison": COMPARISON.md
      - "Report: rig realism": REALISM.md
      - "Report: robustness": ROBUSTNESS.md
      - "Report: beyond the paper": BEYOND.md
      - "Report: real-time rig": RIG.md
  - Reference:
      - Command line: reference/cli.md
      - Scenario keys: reference/scenario-keys.md
      - Result files and statuses: reference/results.md
      - Bad input and limits: reference/limits.md
      - Python API: reference/api.md
  - Architecture: architecture.md
  - Changelog: changelog.md
