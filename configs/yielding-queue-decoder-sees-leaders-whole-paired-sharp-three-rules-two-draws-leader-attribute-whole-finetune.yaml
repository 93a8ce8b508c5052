# configs/yielding-queue-decoder-sees-leaders-whole-paired-sharp-three-rules-two-draws-leader-attribute-head-finetune.yaml
# (TDA) with every weight trained for three more epochs on TD's data, losses and augmentation (TDAW), at the
# learning rate TD ended on (3.125e-5). Why: in TDA only the leader-motion heads learned the attribute; the
# trajectory network and the stop head, which decide where a mode stops behind a leader, learned their
# weights on a graph without it - and the demo's false stops are on queues that start to move, whose leaders
# are `vehicle.stopped` or `vehicle.moving`, not `vehicle.parked`. TD's four more epochs (TDL) are the
# comparison without the attribute.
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
extra_dataroots: [data/town-seed2]
init_checkpoint: outputs/three-rules-two-draws-leader-attribute-head/best.pt
init_decoder: true
counterfactual_data: [data/town-train-counterfactuals-balanced]
paired_weight: 1.0
paired_huber_delta_mps: 0.1
pairs_per_step: 8
epochs: 3
batch_size: 32
lr: 0.00003125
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
  leader_sees_attribute: true
augment:
  agent_dropout_on_counterfactuals: false
  agent_frame_dropout: 0.2
  agent_frame_recall_min: 0.2
