# configs/yielding-queue-decoder-sees-leaders-whole-paired-sharp-three-rules-two-draws-leader-attribute-bridged-lanes-finetune.yaml
# (TDAWG) at four times its learning rate (2.5e-4, the rate the lane-augmented cells K and the path-only cell
# ran at) for 3 epochs (TDAWH). Why: TDAWG at 6.25e-5 learned no robustness of its own - without the bridges
# its weights cost Table 3's lanes 95 % +39.3 % (TDAW +39.7 %), with them +17.7 % (TDAW's weights +16.9 %) -
# while the default, trained 9 epochs under lane dropout at 5e-4, gains the most from the bridges (+12.1 %
# at 95 %, +47.2 % at 80 %). The cells trained under lane dropout without bridges lost the demo town's
# accuracy (0.914-0.930); this asks whether they still do when the lost lanes' gaps are bridged.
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
init_checkpoint: outputs/three-rules-two-draws-leader-attribute-whole/best.pt
init_decoder: true
counterfactual_data: [data/town-train-counterfactuals-balanced]
paired_weight: 1.0
paired_huber_delta_mps: 0.1
pairs_per_step: 8
epochs: 3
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
  leader_sees_attribute: true
  bridge_lane_gaps_m: 45.0
augment:
  lane_dropout: 0.15
  lane_recall_min: 0.7
  path_node_dropout: 0.1
  agent_dropout_on_counterfactuals: false
  agent_frame_dropout: 0.2
  agent_frame_recall_min: 0.2
