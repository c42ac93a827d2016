site_name: formation-control
site_description: Leader-follower formation control of differential-drive robots
docs_dir: docs
site_dir: build/site
strict: true
theme:
  name: material
  features: [navigation.sections, content.code.copy]
plugins:
  - search
  - gen-files:
      scripts: [docs/gen_reference.py]
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            show_source: false
            docstring_style: numpy
            show_root_heading: true
            members_order: source
markdown_extensions:
  - tables
  - admonition
  - pymdownx.superfences
  - toc:
      permalink: true
exclude_docs: |
  gen_reference.py
  benchmarks/**/*.csv
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Scenario files: scenarios.md
  - The paper's experiments: experiments.md
  - The model: model.md
  - Trap families: traps.md
  - Recordings and sensors: recordings.md
  - Runtime (Zenoh, ROS 2): runtime.md
  - Sweeps (dask): sweep.md
  - Benchmarks:
      - Overview: benchmarks.md
      - Paper experiments over seeds: benchmarks/paper_quality.md
      - "Traps: default, trials 0-49": benchmarks/traps_default/summary.md
      - "Traps: default, trials 100-149": benchmarks/traps_default_test/summary.md
      - "Traps: paper and ORCA": benchmarks/traps_others/summary.md
      - Runtime: benchmarks/runtime.md
      - "Traps under perturbations": benchmarks/trap_robustness.md
  - Architecture: architecture.md
  - Reference:
      - Command line: reference/cli.md
      - Scenario file: reference/scenario.md
      - Python API: reference/api.md
