# The car-following decoder (model.decoder: car_following, xhgp/model/car_following.py) on xhgp-town's encoder,
# attention layers, policy and path attention (init_decoder: false: only the decoder starts afresh), trained
# on the town's train split with the losses of configs/town.yaml. Make the town first (configs/town.yaml).
dataroot: data/town-train
version: v1.0-trainval
train_split: train
val_split: train_val
init_checkpoint: xhgp-town
init_decoder: false
epochs: 8
batch_size: 32
lr: 0.001
weight_decay: 0.01
lr_step_epochs: 3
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
  decoder: car_following
