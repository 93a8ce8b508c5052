# yaml-language-server: $schema=../../dsl/schema/study-1.schema.json
# Balanced counterfactual training data: as many variants of world edits that should change nothing for the
# focal car (a car stopped one lane to the left or right, a car stopped behind it) as of edits that should (a
# stopped or slower car ahead, the leader removed, a pedestrian stepping onto the crosswalk ahead), distances
# spread over 8-60 m and several speeds, on the town's *train* split (never val, train_val or the demo
# dataroot). Every label is the re-simulated future, whatever the edit was meant to do. Make the town first
# (configs/town.yaml), then:
#   xhgp cf training-data scenarios/training/counterfactuals-balanced.yaml --variants-per-sample 2 --workers 2 \
#       --out data/town-train-counterfactuals-balanced
version: 1
name: counterfactual-training-balanced
description: >-
  Effect edits (a stopped car ahead at 8-60 m, a slower car ahead at 1-8 m/s and 10-50 m, the leader
  removed, a pedestrian stepping onto the crosswalk ahead: 15 variants) and no-effect edits (a car stopped
  8-60 m ahead one lane to the left or right, a car stopped 8-40 m behind: 15 variants), on every 4th train
  sample whose focal agent is a car.
samples:
  dataroot: ../../data/town-train
  split: train
  category: "vehicle.car"
  every: 4
model_seed: 17
scenarios:
  - name: stopped_ahead
    scenario:
      seed: 21
      sweep:
        distance: {uniform: {low: 8, high: 60}, samples: 6}
      edits:
        - op: insert_agent
          id: stopped_car
          category: vehicle.car
          placement:
            ahead_of: {agent: focal, distance: "${distance} m", along: lane}
          motion: {stopped: true}
  - name: slower_ahead
    scenario:
      seed: 22
      sweep:
        distance: {uniform: {low: 10, high: 50}, samples: 3}
        speed: {uniform: {low: 1, high: 8}, samples: 2}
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
          agents: {category: "vehicle.*", ahead_of: focal, same_lane: true, within: {distance: 60 m}, nearest: 1}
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
  - name: stopped_adjacent_lane
    scenario:
      seed: 23
      sweep:
        distance: {uniform: {low: 8, high: 60}, samples: 6}
        offset: [3.5, -3.5]
      edits:
        - op: insert_agent
          id: stopped_beside
          category: vehicle.car
          placement:
            ahead_of: {agent: focal, distance: "${distance} m", along: lane}
            lateral_offset: "${offset} m"
          motion: {stopped: true}
  - name: stopped_behind
    scenario:
      seed: 24
      sweep:
        distance: {uniform: {low: 8, high: 40}, samples: 3}
      edits:
        - op: insert_agent
          id: stopped_behind
          category: vehicle.car
          placement:
            behind: {agent: focal, distance: "${distance} m", along: lane}
          motion: {stopped: true}
