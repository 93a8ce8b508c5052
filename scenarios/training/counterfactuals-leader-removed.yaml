# yaml-language-server: $schema=../../dsl/schema/study-1.schema.json
# Counterfactual training data for one edit: the leader removed (the nearest vehicle ahead in the focal car's
# lane within 60 m), on every 3rd train sample whose focal agent is a car (never val, train_val or the demo
# dataroot); labels re-simulated. Beside the balanced set, where this edit is 189 of 4,044 samples, for the
# trajectory network that sees its leader (docs/experiments/2026-12-24-the-decoder-sees-its-leader.md).
# Make the town first (configs/town.yaml), then:
#   xhgp cf training-data scenarios/training/counterfactuals-leader-removed.yaml --workers 2 \
#       --out data/town-train-counterfactuals-leader-removed
version: 1
name: counterfactual-training-leader-removed
description: >-
  The leader removed (the nearest vehicle ahead in the same lane within 60 m) on every 3rd train sample whose
  focal agent is a car.
samples:
  dataroot: ../../data/town-train
  split: train
  category: "vehicle.car"
  every: 3
model_seed: 17
scenarios:
  - name: remove_leader
    scenario:
      edits:
        - op: remove_agents
          agents: {category: "vehicle.*", ahead_of: focal, same_lane: true, within: {distance: 60 m}, nearest: 1}
