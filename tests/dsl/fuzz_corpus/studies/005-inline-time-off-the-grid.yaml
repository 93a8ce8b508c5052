version: 1
name: corpus-study
samples: {split: mini_val}
scenarios:
- name: a
  scenario:
    edits: [{op: lane_recall, recall: 0.5}]
    expect: [{quantity: mean_speed, at: 1e-7 s, of: change, below: 1 m/s}]
