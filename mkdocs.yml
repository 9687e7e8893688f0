# The user guide and API reference of lcw: `pip install -e ".[docs]"`, then `mkdocs serve` (or `mkdocs build
# --strict`, as .ci/run does). The pages are the Markdown files of docs/; the reference is generated from the
# docstrings by mkdocstrings, with docs/_ext/sphinx_roles.py turning their Sphinx roles into links.
site_name: lcw
site_description: Limit-cycle walking of a planar three-link biped under a receding-horizon controller
docs_dir: docs
repo_url: null
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy
  palette:
    scheme: default

# docs/_ext holds the build's extension (the Sphinx roles of the docstrings), not pages.
exclude_docs: |
  _ext/

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

extra_css:
  - stylesheets/extra.css

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight:
      use_pygments: true

plugins:
  - search
  - autorefs
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            docstring_section_style: table
            extensions: [docs/_ext/sphinx_roles.py]
            filters: ["!^_"]
            show_submodules: true
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_symbol_type_heading: true
            show_signature_annotations: true
            separate_signature: true
            signature_crossrefs: true
            merge_init_into_class: true
            members_order: source
            heading_level: 1

nav:
  - Home: README.md
  - Getting started: getting-started.md
  - Concepts:
      - The model and the impact: concepts/model.md
      - The simulator: concepts/simulator.md
      - Prediction and the reference family: concepts/prediction.md
      - The gait and the gait family: concepts/gait.md
      - The receding-horizon controller: rhc.md
      - Estimation: estimation.md
      - The ablations: ablations.md
      - Disturbance rejection: disturbance-rejection.md
      - The HZD baseline: concepts/baselines.md
      - Stability analysis: concepts/analysis.md
      - Engines (MuJoCo): concepts/engines.md
      - Sweeps: concepts/sweeps.md
      - Reproducibility and speed: concepts/reproducibility.md
  - How-tos:
      - Disturbances: howto/disturbances.md
      - Uneven ground: howto/ground.md
      - Walking speed on command: howto/speed.md
      - MuJoCo: howto/mujoco.md
      - Sweeps on a laptop or a cluster: howto/sweeps.md
      - Extending the RHC: howto/extend.md
      - The mean first passage time: howto/metastability.md
  - API reference:
      - Overview: reference/README.md
      - lcw: reference/lcw.md
      - lcw.errors: reference/errors.md
      - lcw.config: reference/config.md
      - lcw.kernels: reference/kernels.md
      - lcw.model: reference/model.md
      - lcw.sim: reference/sim.md
      - lcw.engines: reference/engines.md
      - lcw.planning: reference/planning.md
      - lcw.gait: reference/gait.md
      - lcw.rhc: reference/rhc.md
      - lcw.baselines: reference/baselines.md
      - lcw.analysis: reference/analysis.md
      - lcw.visualization: reference/visualization.md
      - lcw.controllers: reference/controllers.md
      - lcw.walks: reference/walks.md
      - lcw.sweeps: reference/sweeps.md
      - lcw.studies: reference/studies.md
      - lcw.cli: reference/cli.md
      - lcw.api: reference/api.md
