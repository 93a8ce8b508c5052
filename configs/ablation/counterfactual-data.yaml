# configs/town-counterfactual.yaml with only the re-simulated
# counterfactual samples - no interaction term, no perception augmentation. Same 24-epoch schedule.
# Its runs and figures: docs/experiments/2026-12-18-ablation-issue-18.md.
dataroot: data/town-train
version: v1.0-trainval
train_split: train
val_split: train_val
counterfactual_data: [data/town-train-counterfactuals]
epochs: 24
batch_size: 32
lr: 0.001
weight_decay: 0.01
lr_step_epochs: 6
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
