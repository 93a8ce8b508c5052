# yaml-language-server: $schema=../../dsl/schema/study-1.schema.json
# The dense variant of counterfactuals.yaml: the same edits on every 2nd train sample (4x its samples).
# Counterfactual training data: world edits on the town's *train* split, each edited sample
# labelled with the re-simulated future of its focal agent (docs/resimulation.md). Distances, speeds and
# places are drawn here independently of the measured edits (scenarios/studies/faithfulness.yaml: a
# stopped car at 30 m, the leader within 30 m, a pedestrian within 40 m, on val samples).
# Make the town first (MODEL.md), then:
#   xhgp cf training-data scenarios/training/counterfactuals-dense.yaml --variants-per-sample 2 --workers 2 \
#       --out data/town-train-counterfactuals-dense
version: 1
name: counterfactual-training-dense
description: >-
  A stopped car ahead on the focal lane at 8-45 m, a slower car ahead (1-6 m/s at 10-40 m), the leader
  removed, a pedestrian stepping onto the crosswalk ahead, and the nearest vehicles removed, on every 2nd
  train sample whose focal agent is a car.
samples:
  dataroot: ../../data/town-train
  split: train
  category: "vehicle.car"
  every: 2
model_seed: 7
scenarios:
  - name: stopped_ahead
    scenario:
      seed: 11
      sweep:
        distance: {uniform: {low: 8, high: 45}, samples: 6}
      edits:
        - op: insert_agent
          id: stopped_car
          category: vehicle.car
          placement:
            ahead_of: {agent: focal, distance: "${distance} m", along: lane}
          motion: {stopped: true}
  - name: slower_ahead
    scenario:
      seed: 12
      sweep:
        distance: {uniform: {low: 10, high: 40}, samples: 3}
        speed: {uniform: {low: 1, high: 6}, samples: 2}
      edits:
        - op: insert_agent
          id: slow_car
          category: vehicle.car
          placement:
            ahead_of: {agent: focal, distance: "${distance} m", along: lane}
          motion: {constant_speed: "${speed} m/s"}
  - name: remove_leader
    scenario:
      edits:
        - op: remove_agents
          agents: {category: "vehicle.*", ahead_of: focal, same_lane: true, within: {distance: 45 m}, nearest: 1}
  - name: pedestrian_crossing
    scenario:
      sweep:
        side: [left, right]
      edits:
        - op: insert_agent
          id: walker
          category: human.pedestrian.adult
          placement:
            on_crosswalk: {agent: focal, within: 45 m, from: "${side}"}
          motion: {constant_speed: 1.4 m/s}
  - name: remove_nearby
    scenario:
      sweep:
        count: [1, 3]
      edits:
        - op: remove_agents
          agents: {category: "vehicle.*", within: {distance: 30 m}, nearest: "${count}"}
