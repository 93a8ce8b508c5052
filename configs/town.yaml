# The recipe for the shipped checkpoint: a larger town from `xhgp synth` (seed 1), made with
#   xhgp synth --out data/town-train --seed 1 --train-scenes 80 --train-val-scenes 12 --val-scenes 24 --mini-train-scenes 0 --mini-val-scenes 0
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
  residual: true  # not in the paper: see MODEL.md
  path_heads: 32  # the reference code's value
