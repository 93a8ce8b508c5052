version: 1
name: corpus-study
checkpoint: missing.pt
samples: {split: mini_val}
scenarios:
- {name: a, scenario: {edits: [{op: lane_recall, recall: 0.5}]}}
