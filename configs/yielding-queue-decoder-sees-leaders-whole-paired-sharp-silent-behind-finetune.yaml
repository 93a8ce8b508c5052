# configs/yielding-queue-decoder-sees-leaders-whole-paired-sharp-finetune.yaml (WPS) with one change: vehicles
# more than 5 m behind the focal car send no vehicle-to-lane or vehicle-to-vehicle message
# (`silence_vehicles_behind`, model/vehicle_messages.py; the graph keeps the paper's edges). Why: WPS still
# reacts to a car stopped 15 m behind in about half of faithfulness-demo's samples, and
# benchmarks/investigations/no_effect_changes.py --channels traced that to the car's vehicle-to-lane edges
# (every vehicle joins every lane node within 10 m, the focal lane's among them) and its vehicle-to-vehicle
# edges: no loss stops a car behind from reaching the encodings the policy reads; this rule does. Same start
# (the leader-layer cell's checkpoint), data, loss, seed and epochs as WPS, so it compares with it alone.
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
