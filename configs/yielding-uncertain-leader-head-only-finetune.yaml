# configs/yielding-until-clear-spread-head-only-finetune.yaml with the per-sample part of each leader's
# acceleration scaled by how uncertain a head says it is (model.leader_uncertainty), that head held to the
# leaders' known futures by the Gaussian likelihood. The spread brought the town's val to xhgp-town's (1.193)
# but drove the inserted stopped car off in some samples (12 % of the probability within 0.5 m of it, 42 %
# of the simulated slowing); the re-simulated futures show a stopped car that stays put, so its uncertainty
# can be learned small while a queue's head at a light keeps a wide one. Make the town (configs/town.yaml):
#   xhgp cf training-data scenarios/training/counterfactuals-balanced.yaml --variants-per-sample 2 --workers 2 \
#       --out data/town-train-counterfactuals-balanced
# Chosen before it ran: the epoch best on train_val (best.pt) is the candidate; shipped as the default only
# if every plain expectation of the shipped scenario files passes with it, its town val minADE_5 is within 1 % of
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
train_only: [decoder.leader_motion, decoder.leader_spread, decoder.leader_uncertainty]
counterfactual_data: [data/town-train-counterfactuals-balanced]
epochs: 6
batch_size: 32
lr: 0.001
weight_decay: 0.01
lr_step_epochs: 2
lr_gamma: 0.5
bc_weight: 0.5
grad_clip: 10.0
flip_probability: 0.5
leader_motion_weight: 1.0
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
  follow: binding
  leader_motion: predicted
  yielding_cap: leader_until_clear
  leader_spread: true
  leader_uncertainty: true
