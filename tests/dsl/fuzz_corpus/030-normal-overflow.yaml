version: 1
name: corpus
scene: {token: ea9a9914e4e0efb8c1271f6f34121266_04f4487d336a5b846613d8458dc5e9f5}
sweep: {p: {normal: {mean: 1e308, std: 1e307}, samples: 2}}
edits:
- {op: lane_recall, recall: '${p}'}
