site_name: robust_impedance
site_description: Robust impedance control (VSMRC) of robot arms, on Pinocchio
docs_dir: docs
site_dir: site
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Getting started: index.md
  - Your own arm: your-own-arm.md
  - A contact task: contact-task.md
  - The certificate: certificate.md
  - Scenario files: scenarios.md
  - Scenario keys: scenario-keys.md
  - The command line: cli.md
  - A real loop's conditions: real-loop.md
  - On a real Franka: franka.md
  - On MuJoCo: mujoco.md
  - Sweeps over the box: sweeps.md
  - The Python API: api.md
  - Results: results.md
  - What is in it: layers.md
  - Architecture: architecture.md
  - Derivations: derivations.md
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            heading_level: 3
            members_order: source
