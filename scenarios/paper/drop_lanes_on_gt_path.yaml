# yaml-language-server: $schema=../../dsl/schema/scenario-1.schema.json
# Drop the first two lane nodes the focal car's recorded future runs along (its ground-truth path): the paper
# finds lanes the most influential input, so the routes should move.
version: 1
name: drop-lanes-on-gt-path
scene: {token: ddc989004eb890ae55b3187e929ab47e_e1e5e821781ef19658655311b68d83a5}
seed: 7
model_seed: 0
checks: {focal_without_lane: warning}
edits:
  - op: drop_lanes
    on_focal_path: {first: 2}
expect:
  - name: the route distribution moves
    quantity: route_change
    above: 50 %
    beyond_noise: true
  - name: routes ending on the recorded path's last lane lose probability
    quantity: route_probability
    lanes: {last_on_focal_path: true}
    ending: true
    of: change
    below: 0 %
