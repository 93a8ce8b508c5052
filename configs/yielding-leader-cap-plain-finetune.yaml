# configs/yielding-leader-cap-finetune.yaml without the counterfactual data: the decoder ablation's cell
# without the balanced counterfactuals (the leader-motion head then learns from recorded futures only). The
# leader-cap cell lagged the recorded car on straights as much as the IDM cap did (-1.72 m at 6 s against
# xhgp-town's -1.11 m), so the cap is not what slows it; this run asks whether the counterfactual data is.
#   xhgp train --config configs/yielding-leader-cap-plain-finetune.yaml --out outputs/yielding-leader-cap-plain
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
epochs: 6
batch_size: 32
lr: 0.0005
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
  yielding_cap: leader
