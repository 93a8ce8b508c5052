# configs/town-counterfactual.yaml with only the perception augmentation -
# no counterfactual samples, no interaction term. Same 24-epoch schedule.
# Its runs and figures: docs/experiments/2026-12-18-ablation-issue-18.md.
dataroot: data/town-train
version: v1.0-trainval
train_split: train
val_split: train_val
epochs: 24
batch_size: 32
lr: 0.001
weight_decay: 0.01
lr_step_epochs: 6
lr_gamma: 0.5
bc_weight: 0.5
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
augment:
  lane_dropout: 0.4
  lane_recall_min: 0.6
  path_node_dropout: 0.1
  agent_dropout: 0.0
  history_noise: 0.3
  history_noise_std_m: 0.3
