# Cell G (configs/yielding-until-clear-queue-then-stop-head-finetune.yaml: the yielding decoder, the queue's
# end, walkers until they clear, its leader-motion and stop heads) with the leader-motion head also seeing
# the nearest pedestrian walking across beyond each leader (model.leader_sees_walkers: the walker head,
# `car_following.WalkerAhead`, starting at nought): only that head trained, on the town's train split and
# the balanced counterfactuals (their walkers onto a crosswalk from either side, 8-45 m ahead), by the
# leader-motion loss on the leaders' known futures and the focal car's minADE. Every other weight is G's.
# Why: on faithfulness-demo's walker onto the crosswalk (104 samples), 64 of the walkers stand beyond another
# agent that leads every mode, and those samples carry 74 % of the simulated slowing (-0.69 m/s at 6 s;
# predicted +0.01): the car in front waits for the walker and the queue with it, and the head predicts each
# leader's motion from its own encoding and gap only
# (docs/experiments/2026-12-24-lane-robustness-parts-and-walkers-beyond-the-leader.md).
# Chosen before it ran: the epoch best on train_val (best.pt) is the candidate, judged by the rule in
# configs/layouts-counterfactual-queue-then-stop-head-finetune.yaml, as the cells beside it were; the
# pedestrian's goal (>= 50 % of the simulated change, correlation >= 0.5) is reported, met or not.
dataroot: data/town-train
version: v1.0-trainval
train_split: train
val_split: train_val
init_checkpoint: outputs/yielding-until-clear-queue-then-stop-head/best.pt
init_decoder: true
train_only: [decoder.walker_ahead]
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
  stop_calibration: true
  leader_sees_walkers: true
