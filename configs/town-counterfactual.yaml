# configs/town.yaml plus three changes: re-simulated counterfactual training samples
# (counterfactual_data, made by `xhgp cf training-data scenarios/training/counterfactuals.yaml`), the
# interaction term on every sampled trajectory (interaction_weight) and perception augmentation (lane-node
# dropout, history noise; no agent dropout: a perceived agent dropped while the label still reacts to it
# teaches the model that agents do not matter). 24 epochs (StepLR every 6): the counterfactual samples make an
# epoch 15 % longer, and the recipe must fit 2 hours on the 2-core machine. Make the town and the counterfactual samples first:
#   xhgp synth --out data/town-train --seed 1 --train-scenes 80 --train-val-scenes 12 --val-scenes 24 --mini-train-scenes 0 --mini-val-scenes 0
#   xhgp cf training-data scenarios/training/counterfactuals.yaml --variants-per-sample 2 --workers 2 --out data/town-train-counterfactuals
# Its runs and figures: docs/experiments/2026-12-17-counterfactual-training.md.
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
interaction_weight: 1.0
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
