# yaml-language-server: $schema=../../dsl/schema/scenario-1.schema.json
# Drop the first two lane nodes the focal car's recorded future runs along (its ground-truth path).
version: 1
name: drop-lanes-on-gt-path
scene: {token: ddc989004eb890ae55b3187e929ab47e_e1e5e821781ef19658655311b68d83a5}
seed: 7
checks: {focal_without_lane: warning}
edits:
  - op: drop_lanes
    on_focal_path: {first: 2}
