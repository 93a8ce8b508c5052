# the counterfactual-data recipe with 4x the re-simulated samples (every 2nd train sample
# instead of every 8th) - no interaction term, no perception augmentation. 12 epochs (StepLR every 3): what
# fits the 2-hour recipe budget on the 2-core machine (about 70 % of the 24-epoch runs' sample-steps).
# Its runs and figures: docs/experiments/2026-12-19-4x-counterfactual-data.md.
dataroot: data/town-train
version: v1.0-trainval
train_split: train
val_split: train_val
counterfactual_data: [data/town-train-counterfactuals-dense]
epochs: 12
batch_size: 32
lr: 0.001
weight_decay: 0.01
lr_step_epochs: 3
lr_gamma: 0.5
bc_weight: 0.5
interaction_weight: 0.0
grad_clip: 10.0
flip_probability: 0.5
seed: 0
model:
  hidden: 32
  layers: 2
  samples_train: 100
  samples_eval: 1000
  modes: 10
  residual: true
  path_heads: 32
