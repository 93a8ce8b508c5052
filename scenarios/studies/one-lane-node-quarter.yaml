# yaml-language-server: $schema=../../dsl/schema/study-1.schema.json
# scenarios/robustness/one_lane_node_dropped.yaml drops one of four chosen lane nodes, each more than 15 m from
# the focal car's recorded path, on one demo scene. This study drops one node drawn at random among those more
# than 15 m (and, second variant, 30 m) from the recorded path, on every 4th val sample of the town: is that
# scene's change of routes and speed typical? Compare checkpoints with --predictor (the first is the baseline):
#   xhgp cf study scenarios/studies/one-lane-node-quarter.yaml --workers 2 --predictor xhgp-town --predictor CK
version: 1
name: one-lane-node-quarter
description: >-
  One lane node away from the recorded path dropped on every 4th val sample of the town: route change, speed
  at 6 s and accuracy.
samples:
  dataroot: ../../data/town-train
  split: val
  every: 4
model_seed: 0
scenarios:
  - name: one-node
    scenario:
      seed: 11
      checks: {focal_without_lane: ignore}
      sweep: {away: [15 m, 30 m]}
      edits:
        - {op: drop_lanes, random: {count: 1, farther_than: "${away}"}}
aggregates: [minADE_5, minADE_10, MissRate_10, mean_speed_6s, route_change]
figure: {parameter: away, metric: route_change, title: "Route change with one far lane node dropped (every 4th val sample)"}
