# yaml-language-server: $schema=../../dsl/schema/scenario-1.schema.json
# Seeded Gaussian noise on every other agent's history positions, std drawn at random five times.
version: 1
extends: base.yaml
name: history-noise
sweep:
  std: {uniform: {low: 0.05, high: 0.5}, samples: 5}
edits:
  - op: history_noise
    std: ${std}
