version: 1
name: corpus
scene: {token: ddc989004eb890ae55b3187e929ab47e_e1e5e821781ef19658655311b68d83a5}
edits: []
expect:
  - {name: slower, quantity: mean_speed, of: change, at: 6 s, below: 0, known_failure: why, known_failure_for: [XHGP-TOWN]}
