version: 1
name: corpus
scene: {token: ddc989004eb890ae55b3187e929ab47e_e1e5e821781ef19658655311b68d83a5}
sweep: {r: {uniform: {low: 1, high: 0}, samples: 3}}
edits:
- {op: lane_recall, recall: '${r}'}
