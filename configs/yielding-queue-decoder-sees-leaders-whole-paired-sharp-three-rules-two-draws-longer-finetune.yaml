# configs/yielding-queue-decoder-sees-leaders-whole-paired-sharp-three-rules-two-draws-finetune.yaml (TD)
# trained on for four more epochs: TD's best epoch was its last (train_val minADE_5 0.961, 0.939, 0.919 over
# its epochs 4-6, still falling), so its recipe was stopped before it had learned what it could. Same data
# (the town's train split, the second draw `data/town-seed2`, the balanced counterfactuals), same losses and
# augmentation, from TD's best.pt and at the learning rate TD ended on (3.125e-5), halved after two epochs.
# The optimiser's moments start afresh (a fine-tune from a checkpoint, not a resume).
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
init_checkpoint: outputs/yielding-queue-decoder-sees-leaders-whole-paired-sharp-three-rules-two-draws/best.pt
init_decoder: true
counterfactual_data: [data/town-train-counterfactuals-balanced]
paired_weight: 1.0
paired_huber_delta_mps: 0.1
pairs_per_step: 8
epochs: 4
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
augment:
  agent_dropout_on_counterfactuals: false
  agent_frame_dropout: 0.2
  agent_frame_recall_min: 0.2
