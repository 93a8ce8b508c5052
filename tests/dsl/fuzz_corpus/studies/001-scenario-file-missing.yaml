version: 1
name: corpus-study
samples: {split: mini_val}
scenarios:
- {name: a, file: no-such-scenario.yaml}
