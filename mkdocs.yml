# The documentation site: `make docs` builds it into site/ (offline, strict: a broken link,
# a missing reference or a docstring warning fails). MkDocs + Material + mkdocstrings: the
# pages in docs/ are Markdown already, so they are used as they are (docs/api/ for the API
# reference from the numpydoc docstrings; the tutorial notebook is added by docs/hooks.py).
site_name: parapath
site_description: Energy- and time-optimal trajectory planning for parallel manipulators
docs_dir: docs
site_dir: site
exclude_docs: |
  hooks.py
  griffe_roles.py
strict: true
use_directory_urls: false  # the site works opened from disk (file://), no server needed
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
  nav:
    not_found: warn
    omitted_files: warn

theme:
  name: material
  font: false  # no Google Fonts: the site works offline
  features:
    - navigation.sections
    - navigation.top
    - navigation.indexes
    - content.code.copy
    - toc.follow
  palette:
    primary: indigo

plugins:
  - search
  - mkdocs-jupyter:
      include: ["tutorial.ipynb"]
      execute: false  # docs/hooks.py executes it once (or takes the tests' executed copy)
      include_source: true
      ignore_h1_titles: true
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            extensions:
              - docs/griffe_roles.py:SphinxRoles
            docstring_style: numpy
            show_source: false
            show_if_no_docstring: true
            show_root_heading: true
            show_root_full_path: true
            show_symbol_type_heading: true
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: false
            heading_level: 2

hooks:
  - docs/hooks.py

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.arithmatex:
      generic: true

nav:
  - Home: index.md
  - Tutorial (notebook): tutorial.ipynb
  - Plan a move:
      - The optimisation problem: problem.md
      - Joint trajectories (B-splines): trajectory.md
      - Optimizers: optimizers.md
      - The paper's GA (GAOT): gaot.md
      - Minimum time under torque limits: time_optimal.md
      - Output files and folders: outputs.md
  - Bring your own robot:
      - Robots, the protocol, adding one: robots.md
      - MJCF models: mjcf.md
      - A five-bar and a Stewart platform: mjcf_examples.md
      - The Delta robot: delta.md
  - The energy a drive draws: actuators.md
  - Studies and reports:
      - Sweeps on Dask: sweeps.md
      - Reports, the 3D view, the browser check: reports.md
  - Models and checks:
      - CaPaMan kinematics: kinematics.md
      - CaPaMan dynamics: dynamics.md
      - Verification against MuJoCo: verification.md
      - Compiled kernels: kernels.md
      - "Architecture: the layers": architecture.md
  - API reference:
      - api/index.md
      - Robots: api/robots.md
      - Problem: api/problem.md
      - Optimizers: api/optimizers.md
      - Trajectory: api/trajectory.md
      - Actuators: api/actuators.md
      - Configuration: api/config.md
      - Reporting: api/reporting.md
      - Studies: api/studies.md
