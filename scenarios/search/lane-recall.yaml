# yaml-language-server: $schema=../../dsl/schema/scenario-1.schema.json
# At which lane recall does the predicted route leave the recorded path? The robustness sample with the
# share of lane nodes kept (their choice seeded by the file) as the search space.
#   xhgp cf search scenarios/search/lane-recall.yaml --boundary recall --tolerance 0.05
version: 1
name: lane-recall
description: Lane nodes kept at a recall of 0-1; the routes ending on the recorded path keep their probability.
scene: {token: ea9a9914e4e0efb8c1271f6f34121266_04f4487d336a5b846613d8458dc5e9f5}
seed: 11
model_seed: 0
checks: {focal_without_lane: ignore}
sweep:
  recall: {uniform: {low: 0.0, high: 1.0}, samples: 1}
edits:
  - op: lane_recall
    recall: ${recall}
expect:
  - name: routes ending on the recorded path's last lane keep most of their probability
    quantity: route_probability
    lanes: {last_on_focal_path: true}
    ending: true
    of: relative_change
    above: -50 %
