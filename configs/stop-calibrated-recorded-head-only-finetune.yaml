# configs/stop-calibrated-head-only-finetune.yaml with the stop head trained on the recorded traffic alone
# (no counterfactual data). Why: trained with the balanced counterfactuals (half of them a car stopped in the
# way), that head put 0.406 of the town val's probability on stopping where 0.354 of the recorded cars stop
# (xhgp-town: 0.405); a head that is to match the recorded share should see the recorded traffic only.
# xhgp-town with a stop head (model.stop_calibration, xhgp/model/stop_calibration.py): each distinct path's
# P(stopped at 6 s), from its context and the first agent in its way, re-weights the path's stopping and
# moving samples, so the modes' probabilities follow it; the trajectories are xhgp-town's own. Why: every
# cell of docs/experiments/2026-12-24-yielding-with-leader-motion.md inherits xhgp-town's false stops
# (17-20 % of the probability on stopping for cars still moving at 6 s on the town's val and the held-out
# layout): best-of-K training keeps stopping samples in every scene and k-means gives them their share.
# Only the stop head is trained (train_only), on the recorded outcomes. Make the town (configs/town.yaml).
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
train_only: [stop_head]
epochs: 6
batch_size: 32
lr: 0.001
weight_decay: 0.01
lr_step_epochs: 2
lr_gamma: 0.5
bc_weight: 0.5
grad_clip: 10.0
flip_probability: 0.5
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
  stop_calibration: true
