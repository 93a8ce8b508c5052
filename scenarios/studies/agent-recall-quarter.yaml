# yaml-language-server: $schema=../../dsl/schema/study-1.schema.json
# The agent-recall sweep of scenarios/robustness/agent_recall_sweep.yaml (history frames of the agents within
# 20 m masked at recall 0.2 ... 1.0) on every 4th val sample of the town instead of its one demo scene: is that
# scene's route change typical? Compare checkpoints with --predictor (the first is the baseline):
#   xhgp cf study scenarios/studies/agent-recall-quarter.yaml --workers 2 --predictor xhgp-town --predictor CK
version: 1
name: agent-recall-quarter
description: >-
  The shipped agent-recall sweep on every 4th val sample of the town: route change and accuracy when history
  frames of the nearby agents go missing.
samples:
  dataroot: ../../data/town-train
  split: val
  every: 4
model_seed: 0
scenarios:
  - name: agents
    file: ../robustness/agent_recall_sweep.yaml
aggregates: [minADE_5, minADE_10, MissRate_10, mean_speed_6s, route_change]
figure: {parameter: recall, metric: route_change, title: "Route change with agent recall (every 4th val sample)"}
