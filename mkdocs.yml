site_name: aavsim
site_description: MuJoCo simulator of autonomous amphibious vehicles rescuing flood victims, with NBO guidance
repo_url: ""
docs_dir: docs
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
hooks:
  - docs/hooks.py
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            show_source: false
            docstring_style: google
            show_root_heading: true
            members_order: source
            docstring_options:
              warn_unknown_params: false
              warn_missing_types: false
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: [.]
      check_paths: true
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Command line: cli.md
  - Scenario files: scenarios.md
  - Worlds beyond the paper's V: worlds.md
  - The true world: true-world.md
  - Planners: planners.md
  - Calibrating the planner's model: calibration.md
  - Campaigns and Ray: campaigns.md
  - Rerun and video: rerun-video.md
  - Environments: environments.md
  - Results:
      - results.md
      - The worlds beyond the V: results/terrain.md
      - Terrain ladder tables: results/ladder_terrain.md
      - The fidelity ladder: results/ladder.md
      - Calibration: results/calibration.md
      - Calibration ladder: results/calibration_ladder.md
      - Ladder tables: results/ladder_tables.md
      - Physics and speed: results/physics.md
      - Campaign efficiency: results/campaign.md
      - Physics vehicles, numpy victims: results/split.md
      - Planners (kinematic): results/planners_mc_kinematic.md
      - Planners (MuJoCo): results/planners_mc_mujoco.md
      - Pivot study: results/planners_mc_pivot.md
      - Planner speed: results/planner.md
      - Planner bound: results/planner_bound.md
      - Predictability: results/predictability.md
      - Rendering: results/render.md
      - Stalls: results/stalls.md
      - Visibility: results/visibility.md
  - Models:
      - The vehicle: models/aav.md
      - The victim: models/victim.md
  - Design: DESIGN.md
  - Internal contracts: CONTRACTS.md
  - API reference: api.md
  - Changelog: changelog.md
exclude_docs: |
  hooks.py
