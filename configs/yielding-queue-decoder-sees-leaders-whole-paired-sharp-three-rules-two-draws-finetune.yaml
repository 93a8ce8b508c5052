# configs/yielding-queue-decoder-sees-leaders-whole-paired-sharp-three-rules-finetune.yaml (TR: WPS's recipe
# with the three message rules on) with a second draw of the same town's traffic beside the training split:
# 60 scenes of `xhgp synth --seed 2`, recorded traffic only (the balanced counterfactuals stay the seed-1
# town's). Why: the town's train split (seed 1) holds more stop-and-go than the demo or the held-out layout -
# of the creeping cars (0.5-4 m/s) that accelerate behind an accelerating car, 35 % are stopped again 6 s
# later in the train split, 16 % in seed 2's, 0 % of 30 in the demo's mini_val, 13 % on the held-out layout
# (benchmarks/investigations/creeping_restarts.py). Seed 2 is not the demo's seed (7) and not the held-out
# layout. And agent frame dropout (20 % of the graphs lose history frames of their other agents, each kept
# with a recall from [0.2, 1]; counterfactual graphs keep each agent's most recent frame), the augmentation
# that made the agent-recall sweep pass before (docs/experiments/2026-12-21-agent-frame-dropout.md): every
# WPS cell fails its "nor the accuracy" (minADE_10 within +-20 %), a plain expectation of the shipping rule.
# Make the second draw:
#   xhgp synth --out data/town-seed2 --seed 2 --train-scenes 60 --train-val-scenes 0 --val-scenes 0 \
#     --mini-train-scenes 0 --mini-val-scenes 0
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
augment:
  agent_dropout_on_counterfactuals: false
  agent_frame_dropout: 0.2
  agent_frame_recall_min: 0.2
