# configs/yielding-queue-decoder-sees-controls-paired-finetune.yaml (the trajectory network sees each path's
# first agent in the way and its first stop line or light) with the leader-removed counterfactuals beside the
# balanced ones (2,820 samples; scenarios/training/counterfactuals-leader-removed.yaml). Why: those samples
# moved the leader removed (14 -> 19 % of the simulated change) at every accuracy figure's cost when the
# layer saw only the leader, because it learned "nobody close ahead is faster" also for cars the recorded
# traffic has standing first at a light; with the distance to the line on the path it can tell the two apart.
# Make the set first:
#   xhgp cf training-data scenarios/training/counterfactuals-leader-removed.yaml --workers 2 \
#       --out data/town-train-counterfactuals-leader-removed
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
init_checkpoint: outputs/yielding-until-clear-queue-then-stop-head/best.pt
init_decoder: true
train_only: [decoder.leader_context, decoder.control_context]
counterfactual_data: [data/town-train-counterfactuals-balanced, data/town-train-counterfactuals-leader-removed]
paired_weight: 1.0
pairs_per_step: 8
epochs: 6
batch_size: 32
lr: 0.001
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
  follow: queue
  leader_motion: predicted
  yielding_cap: leader_until_clear
  stop_calibration: true
  decoder_sees_leaders: true
  decoder_sees_controls: true
