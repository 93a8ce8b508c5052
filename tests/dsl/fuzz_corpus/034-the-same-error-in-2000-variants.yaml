version: 1
name: corpus
scene: {token: ea9a9914e4e0efb8c1271f6f34121266_04f4487d336a5b846613d8458dc5e9f5}
checks: {focal_without_lane: ignore}
sweep:
  recall: {uniform: {low: 0.1, high: 0.9}, samples: 1000}
  k: [1, 2]
edits:
- {op: lane_recall, recall: '${recall}'}
- {op: remove_agents, agents: {token: nobody}}
