# yaml-language-server: $schema=../../dsl/schema/study-1.schema.json
# The paper's Table 3 on the synthetic town's val split: lane recall and dynamic-agent recall at
# 100 / 95 / 90 / 80 / 50 / 20 / 0 %. Make the town first (MODEL.md, about 30 s):
#   xhgp synth --out data/town-train --seed 1 --train-scenes 80 --train-val-scenes 12 --val-scenes 24 \
#              --mini-train-scenes 0 --mini-val-scenes 0
# then: xhgp cf study scenarios/studies/recall.yaml --workers 2
version: 1
name: recall
description: >-
  Lane recall (each lane node kept with probability p) and agent recall (each history frame of the agents
  within 20 m of the focal agent kept with probability p), the paper's Table 3, on every val sample.
samples:
  dataroot: ../../data/town-train
  split: val
model_seed: 0
scenarios:
  - name: lanes
    scenario:
      seed: 11
      checks: {focal_without_lane: ignore}
      sweep: {recall: [1.0, 0.95, 0.9, 0.8, 0.5, 0.2, 0.0]}
      edits:
        - {op: lane_recall, recall: "${recall}"}
  - name: agents
    scenario:
      seed: 11
      sweep: {recall: [1.0, 0.95, 0.9, 0.8, 0.5, 0.2, 0.0]}
      edits:
        - {op: agent_recall, recall: "${recall}"}
figure: {parameter: recall, metric: minADE_5, title: "Relative change of minADE_5 with lane and agent recall"}
most_affected: 5
