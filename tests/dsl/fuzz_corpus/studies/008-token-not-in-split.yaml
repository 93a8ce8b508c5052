version: 1
name: corpus-study
samples: {split: mini_val, tokens: [abc_def]}
scenarios:
- {name: a, scenario: {edits: [{op: lane_recall, recall: 0.5}]}}
