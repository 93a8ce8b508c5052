# The yielding decoder (model.decoder: yielding, xhgp/model/yielding_decoder.py) on xhgp-town: every weight of
# xhgp-town, its paper decoder included (init_decoder: true keeps it; only the decoder's IDM head starts
# afresh), fine-tuned on the town's train split with the losses of configs/town.yaml. Make the town first.
# Chosen before it ran: its last epoch (last.pt) is the candidate; shipped as the default only if every plain
# expectation of the shipped scenario files passes with it, its town val minADE_5 is within 1 % of
# xhgp-town's (<= 1.202), its demo mini_val minADE_5 is no worse than xhgp-town's (<= 0.829), its
# probability on stopping for cars still moving at 6 s is at most 4 % on the demo's mini_val and 8 % on the
# held-out layout, and on faithfulness-demo's stopped car ahead it predicts at least 80 % of the simulated
# change at 6 s; every other figure of the goals is reported, met or not (docs/experiments/).
dataroot: data/town-train
version: v1.0-trainval
train_split: train
val_split: train_val
init_checkpoint: xhgp-town
init_decoder: true
epochs: 4
batch_size: 32
lr: 0.0005
weight_decay: 0.01
lr_step_epochs: 2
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
  decoder: yielding
