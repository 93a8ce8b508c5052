# yaml-language-server: $schema=../../dsl/schema/study-1.schema.json
# A quarter of the paper's Table 3 on the synthetic town: every 4th val sample (1,094), lane recall 100 / 95 /
# 80 / 50 % and agent recall 0 % - the figures MODEL.md compares checkpoints on. Make the town first
# (scenarios/studies/recall.yaml says how); another checkpoint: add `checkpoint: PATH` (relative to this file).
#   xhgp cf study scenarios/studies/recall-quarter.yaml --workers 2
version: 1
name: recall-quarter
description: >-
  Lane recall and agent recall on every 4th val sample of the town: a quarter-size Table 3 for comparing
  checkpoints.
samples:
  dataroot: ../../data/town-train
  split: val
  every: 4
model_seed: 0
scenarios:
  - name: lanes
    scenario:
      seed: 11
      checks: {focal_without_lane: ignore}
      sweep: {recall: [1.0, 0.95, 0.8, 0.5]}
      edits:
        - {op: lane_recall, recall: "${recall}"}
  - name: agents
    scenario:
      seed: 11
      sweep: {recall: [0.0]}
      edits:
        - {op: agent_recall, recall: "${recall}"}
figure: {parameter: recall, metric: minADE_5, title: "Relative change of minADE_5 with lane and agent recall (every 4th val sample)"}
most_affected: 0
