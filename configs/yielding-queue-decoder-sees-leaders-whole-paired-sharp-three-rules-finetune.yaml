# configs/yielding-queue-decoder-sees-leaders-whole-paired-sharp-own-lanes-finetune.yaml (WPS with vehicles
# behind silenced and vehicles joining only their own lanes) with the third rule: a vehicle standing on no
# lane the focal car can drive onto without changing lanes sends no vehicle-to-vehicle message
# (`silence_standing_vehicles_aside`, model/vehicle_messages.py). Why: with WPS's weights and the three
# rules (no training) faithfulness-demo's car stopped in the adjacent lane stays within the noise floor in
# 91 % of the samples (two rules: 77 %) and the town's val minADE_5 is 1.168 / 1.196 at run seeds 0 / 1
# (two rules 1.199 / 1.233), but the demo's is worse at four of five run seeds (mean 0.842 against 0.800):
# the rule silences 85 % of the demo's standing vehicles' vehicle-to-vehicle messages, which weights
# trained with them read. Same start, data, loss, seed and epochs as WPS.
# Chosen before it ran: the same shipping rule as WPS - the epoch best on train_val (best.pt) is the
# candidate; shipped as the default only if every plain expectation of the shipped scenario files passes
# with it, its town val minADE_5 is within 1 % of xhgp-town's (<= 1.202), its demo mini_val minADE_5 is no
# worse than xhgp-town's (<= 0.829), its probability on stopping for cars still moving at 6 s is at most 4 %
# on the demo's mini_val and 8 % on the held-out layout, and on faithfulness-demo's stopped car ahead it
# predicts at least 80 % of the simulated change at 6 s; every other figure of the goals is reported.
dataroot: data/town-train
version: v1.0-trainval
train_split: train
val_split: train_val
init_checkpoint: outputs/yielding-queue-decoder-sees-leaders-paired/best.pt
init_decoder: true
counterfactual_data: [data/town-train-counterfactuals-balanced]
paired_weight: 1.0
paired_huber_delta_mps: 0.1
pairs_per_step: 8
epochs: 6
batch_size: 32
lr: 0.00025
weight_decay: 0.01
lr_step_epochs: 2
lr_gamma: 0.5
bc_weight: 0.5
grad_clip: 10.0
flip_probability: 0.5
leader_motion_weight: 1.0
stop_weight: 1.0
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
  decoder_sees_leaders: true
  silence_vehicles_behind: true
  vehicles_join_own_lanes: true
  silence_standing_vehicles_aside: true
