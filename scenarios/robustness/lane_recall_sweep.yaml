# yaml-language-server: $schema=../../dsl/schema/scenario-1.schema.json
# The paper's Table 3, lanes: each lane node kept independently with probability recall.
version: 1
extends: base.yaml
name: lane-recall-sweep
sweep:
  recall: [0.95, 0.9, 0.8, 0.5, 0.2, 0.0]
edits:
  - op: lane_recall
    recall: ${recall}
