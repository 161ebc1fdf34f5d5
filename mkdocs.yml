site_name: motionbase
site_description: Kinematics, dynamics, cueing, control and live driving of simulator motion bases
docs_dir: docs
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - Tutorials:
      - Your first hour: tutorials/first-hour.md
  - How-to guides:
      - Size and check a machine: howto/size-a-machine.md
      - Connect a driving game and a rig: howto/driving-game.md
      - Drive a Moog 6DOF2000E: howto/moog.md
      - Tune the cueing for a machine: howto/tune-cueing.md
      - A controller in Python: howto/controller.md
  - The machine model in Python: python-api.md
  - Conventions: model.md
  - Kinematics: kinematics.md
  - Dynamics: dynamics.md
  - The paper's study: paper.md
  - Viewer: viewer.md
  - Workspace: workspace.md
  - Motion cueing: cueing.md
  - Optimal cueing (MPC): mpc.md
  - Run it live: live.md
  - Drive it (driving games, Moog): drive.md
  - Two machines (Stewart platform): machines.md
  - Control: control.md
  - Identification: identification.md
  - Design at scale: sweep.md
  - Speed: speed.md
  - Command line: cli.md
  - Errata: errata.md
  - Robustness: robustness.md
  - Development notes:
      - Test-suite timings: notes/test-suite.md
      - Tuning history: notes/cueing-history.md
      - "Optimal cueing: earlier measurements": notes/mpc-history.md
      - "Two machines: earlier measurements": notes/machines-history.md
      - "Speed: earlier measurements and hosts": notes/speed-history.md
      - "Run it live: earlier measurements": notes/live-history.md
      - "Control: earlier measurements": notes/control-history.md
  - API reference:
      - reference/index.md
      - Parameters and trajectories: reference/core.md
      - Kinematics: reference/kinematics.md
      - Dynamics: reference/dynamics.md
      - Workspace: reference/workspace.md
      - Motion cueing: reference/cueing.md
      - Live driver and guard: reference/live.md
      - Machines and their comparison: reference/machines.md
      - Control: reference/control.md
      - Identification: reference/identification.md
      - Sweeps: reference/sweep.md
      - Study, sizing, viewer, benchmark: reference/tools.md
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
exclude_docs: |
  benchmark.json
