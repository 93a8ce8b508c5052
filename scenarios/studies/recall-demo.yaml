# yaml-language-server: $schema=../../dsl/schema/study-1.schema.json
# A small version of recall.yaml on the shipped demo town, 12 samples of mini_val and four recall levels
# (the test suite runs it): xhgp cf study scenarios/studies/recall-demo.yaml
version: 1
name: recall-demo
description: >-
  Lane recall (each lane node kept with probability p) and agent recall (each history frame of the agents
  within 20 m of the focal agent kept with probability p), the paper's Table 3, on 12 demo samples.
samples:
  split: mini_val
  every: 12
  limit: 12
model_seed: 0
scenarios:
  - name: lanes
    scenario:
      seed: 11
      checks: {focal_without_lane: ignore}
      sweep: {recall: [1.0, 0.8, 0.5, 0.0]}
      edits:
        - {op: lane_recall, recall: "${recall}"}
  - name: agents
    scenario:
      seed: 11
      sweep: {recall: [1.0, 0.8, 0.5, 0.0]}
      edits:
        - {op: agent_recall, recall: "${recall}"}
figure: {parameter: recall, metric: minADE_5, title: "Relative change of minADE_5 with lane and agent recall"}
most_affected: 2
bootstrap: {resamples: 500}
