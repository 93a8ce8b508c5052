version: 1
name: corpus-study
samples: {split: mini_val}
scenarios:
- {name: a, file: /tmp}
