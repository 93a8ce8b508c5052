version: 1
name: corpus-study
samples: {split: mini_val, dataroot: nowhere}
scenarios:
- {name: a, scenario: {edits: [{op: lane_recall, recall: 0.5}]}}
