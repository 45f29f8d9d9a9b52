# The documentation site: `mkdocs build --strict` (tests/test_packaging.py builds it) or
# `mkdocs serve` for a local preview. The pages are the Markdown files of docs/.
site_name: cpscene
site_description: Constraint-programming solver for style-compatible, multi-room indoor scene synthesis
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  *.py
nav:
  - Home: index.md
  - Command line: cli.md
  - House schema: house.md
  - Data: data.md
  - Recommendation (lists): recommendation.md
  - Style: style.md
  - Spatial groups: groups.md
  - Formulation: formulation.md
  - Solver: solver.md
  - Baselines: baselines.md
  - Benchmarks: benchmarks.md
  - Service: service.md
  - Architecture: architecture.md
