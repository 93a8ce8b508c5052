version: 1
name: corpus
scene: {token: ddc989004eb890ae55b3187e929ab47e_e1e5e821781ef19658655311b68d83a5}
sweep: {n: {normal: {mean: 0.5, std: -0.0}, samples: 2}}
edits:
  - {op: lane_recall, recall: "${n}"}
