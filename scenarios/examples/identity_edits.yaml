# yaml-language-server: $schema=../../dsl/schema/scenario-1.schema.json
# Every edit with its identity parameters: nothing may change, down to the last bit of the prediction.
version: 1
name: identity-edits
description: Shift 0, rotate 0, scale_speed 1, shift_time 0, recall 100 %, noise 0 - the factual scene again.
scene: {token: ddc989004eb890ae55b3187e929ab47e_e1e5e821781ef19658655311b68d83a5}
seed: 3
model_seed: 0
edits:
  - op: modify_trajectory
    agents: {role: other}
    shift: {x: 0 m, y: 0 m}
  - op: modify_trajectory
    agents: {category: "vehicle.*", nearest: 1}
    rotate: 0 deg
    scale_speed: 1
    shift_time: 0 s
  - op: lane_recall
    recall: 100 %
  - op: agent_recall
    recall: 100 %
  - op: history_noise
    std: 0 m
  - op: drop_edges
    relation: p2v
    fraction: 0 %
expect:
  - name: identical to the factual prediction
    quantity: identical_to_factual
