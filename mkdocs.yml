site_name: MecanumTrack
site_description: A Gymnasium environment for trajectory tracking with a four-Mecanum-wheel robot, its classical controllers and residual RL.
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  *.py
  __pycache__/

theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy
  palette:
    - scheme: default

hooks:
  - docs/hooks.py

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: public
            heading_level: 2

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.inlinehilite

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The environment: environment.md
  - Scenarios: scenarios.md
  - Real-robot effects: real-robot-effects.md
  - Physics: physics.md
  - Controllers:
      - controllers/index.md
      - PID: controllers/pid.md
      - SMC: controllers/smc.md
      - NNASMC: controllers/nnasmc.md
      - Delay and beliefs: controllers/beliefs.md
      - ADRC: controllers/adrc.md
      - MPC: controllers/mpc.md
      - Tuning: controllers/tuning.md
  - Residual RL: residual-rl.md
  - Evaluation: evaluation.md
  - Command-line reference: cli.md
  - API reference:
      - api/index.md
      - mecanum_gym: api/mecanum_gym.md
      - baselines: api/baselines.md
      - agents: api/agents.md
      - train: api/train.md
  - Results:
      - results/index.md
      - The paper reproduction: results/paper.md
      - Robustness: results/robustness.md
      - Residual RL on randomized: results/residual-randomized.md
      - Residual RL on randomized_s2r: results/residual-s2r.md
      - Delay-aware comparators: results/comparators.md
      - Residual RL that identifies its plant: results/residual-adaptive.md
      - Tuning and Pareto: results/tuning.md
      - Performance: results/performance.md
  - Development: development.md
