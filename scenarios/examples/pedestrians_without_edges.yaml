# yaml-language-server: $schema=../../dsl/schema/scenario-1.schema.json
# A graph-level edit: the same scene with every pedestrian-to-vehicle edge dropped.
version: 1
name: pedestrians-without-edges
scene: {token: ddc989004eb890ae55b3187e929ab47e_e1e5e821781ef19658655311b68d83a5}
seed: 3
edits:
  - op: drop_edges
    relation: p2v
