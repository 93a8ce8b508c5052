version: 1
name: corpus
scene: {token: ea9a9914e4e0efb8c1271f6f34121266_04f4487d336a5b846613d8458dc5e9f5}
edits:
- {op: lane_recall, recall: 0.5}
expect:
- {quantity: route_probability, lanes: {near: {x: 5 s, y: 0, distance: 10}}, of: change, below: 0.5}
- {quantity: route_probability, lanes: {near: {x: 0, y: 10 m, distance: 3 km/h}}, of: change, below: 0.5}
