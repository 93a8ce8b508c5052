# configs/town.yaml plus perception augmentation: lane-node dropout (a graph's lane nodes kept
# with a recall drawn from [0.5, 1], and now and then one node of the recorded path dropped), agent dropout
# and history noise. The behaviour-cloning target when a node of the recorded path is dropped: the path as
# far as the perceived lanes carry it, the goal at its last node (xhgp/training/augment.py). Make the town first:
#   xhgp synth --out data/town-train --seed 1 --train-scenes 80 --train-val-scenes 12 --val-scenes 24 --mini-train-scenes 0 --mini-val-scenes 0
# Its runs and figures: docs/experiments/2026-12-17-perception-augmentation.md.
dataroot: data/town-train
version: v1.0-trainval
train_split: train
val_split: train_val
epochs: 32
batch_size: 32
lr: 0.001
weight_decay: 0.01
lr_step_epochs: 8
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
  lane_dropout: 0.5
  lane_recall_min: 0.5
  path_node_dropout: 0.1
  agent_dropout: 0.3
  agent_recall_min: 0.0
  history_noise: 0.3
  history_noise_std_m: 0.3
