# configs/yielding-until-clear-head-only-finetune.yaml with model.follow: queue - a mode also stays behind
# the nearest vehicle standing beyond its first agent in the way (the end of the queue that agent is in),
# less that agent's length and a jam gap (xhgp/model/in_the_way.py, queue_end). Why: of the probability the
# until-clear cell keeps moving behind a car stopped 30 m ahead, most was on modes behind a standing queue
# whose head the leader-motion head predicts to drive off (+0.9 m/s^2, 4.6 m ahead) while the inserted car
# keeps the queue standing (benchmarks/investigations/in_the_way_share.py; docs/experiments/
# 2026-12-24-stop-head-and-where-false-stops-come-from.md). On the until-clear cell's weights with no training
# the rule took the predicted change from -1.82 to -2.01 m/s of the simulated -3.40; trained here with it, so
# that the head learns what a queue's end does. Only the leader-motion head is trained, every other weight
# xhgp-town's. Make the town (configs/town.yaml) and:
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
train_only: [decoder.leader_motion]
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
  follow: queue
  leader_motion: predicted
  yielding_cap: leader_until_clear
