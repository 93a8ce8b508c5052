# configs/ablation/counterfactual-dense-augmented.yaml on the 24-epoch schedule
# (StepLR every 6) of the other counterfactual runs, to separate the recipe from the 12-epoch schedule
# its first run was confounded with.
# Its runs and figures: docs/experiments/2026-12-20-24-epoch-schedule.md.
dataroot: data/town-train
version: v1.0-trainval
train_split: train
val_split: train_val
counterfactual_data: [data/town-train-counterfactuals-dense]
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
augment:
  lane_dropout: 0.3
  lane_recall_min: 0.7
  path_node_dropout: 0.1
  agent_dropout: 0.3
  agent_recall_min: 0.0
  agent_dropout_on_counterfactuals: false
  history_noise: 0.3
  history_noise_std_m: 0.3
