# yaml-language-server: $schema=../../dsl/schema/scenario-1.schema.json
# One lane node masked, far (more than 15 m) from the focal car's recorded path: the paper's lane-recall study
# implies that one such node changes little.
version: 1
extends: base.yaml
name: one-lane-node-dropped
sweep:
  node: [8, 22, 42, 56]
edits:
  - op: drop_lanes
    ids: ["${node}"]
expect:
  - name: the routes hardly move
    quantity: route_change
    at_most: 10 %
  - name: the speed at 6 s stays within 5 %
    quantity: mean_speed
    at: 6 s
    of: relative_change
    between: [-5 %, 5 %]
