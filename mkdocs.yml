# The docs as a site: `make docs` (scripts/build_docs.py) builds it into site/, with the README as
# its home page; --strict makes a broken link an error (CI runs it).
site_name: isac-uav
site_description: A ROS 2 Jazzy ISAC payload for a UAV that keeps its downlink secret (arXiv:2306.14140)
docs_dir: build/docs
site_dir: site
theme:
  name: material
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The paper's figures: figures.md
  - Studies: studies.md
  - Sweeps: sweeps.md
  - Recording and replaying: recording.md
  - Robustness: robustness.md
  - A fleet: fleet.md
  - Topic contract: topics.md
  - Parameters: parameters.md
  - Architecture: architecture.md
  - Design notes: design.md
  - The radar at the signal level: radar.md
  - A friendly jammer UAV: jammer.md
  - Benchmarks: benchmarks.md
  - Mutation testing: mutation.md
  - Development: development.md
validation:
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
