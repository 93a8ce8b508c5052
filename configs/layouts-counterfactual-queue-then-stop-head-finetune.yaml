# The run of configs/layouts-counterfactual-queue-head-only-finetune.yaml (its best.pt: run that config
# first, to outputs/layouts-counterfactual-queue-head-only) with a stop head trained on the recorded traffic
# alone, every other weight kept: cell G's recipe (configs/yielding-until-clear-queue-then-stop-head-finetune.yaml)
# on the default's weights.
# Chosen before either ran (2026-12-24, after cell G's figures were known, so its thresholds are set against
# the two shipped checkpoints, not against the goals, which no cell has met): the epoch best on train_val
# (best.pt) is the candidate; it replaces xhgp-layouts-counterfactual as the default only if
#   - every plain expectation of the shipped scenario files passes with it;
#   - it is no worse than the default on the held-out layout's MR_10 (<= 0.393) and on Table 3's lanes 95 %
#     and 80 % (<= +23.4 %, <= +100.6 % minADE_5, whole val), and agents 0 % stays within the paper's +9 %;
#   - its town val minADE_5 and MR_10 are within 2 % of the default's (<= 1.207, <= 0.310);
#   - on the demo town's mini_val its minADE_5 and minFDE_1 are no worse than xhgp-town's (<= 0.829, <= 5.03);
#   - its false stops (probability on modes slower than 1 m/s at 6 s for cars faster than 5 m/s then) are no
#     worse than xhgp-town's on the demo (<= 8.2 %) and on the held-out layout (<= 18.0 %);
#   - on faithfulness-demo's stopped car ahead it predicts at least 50 % of the simulated change at 6 s with
#     at most 5 % of the probability within 0.5 m of the car (the default on faithfulness-demo: 30 %, 12.7 %;
#     40 %, 16 % was its val figure).
# Every figure of issue 37's goals is reported beside these, met or not (docs/experiments/).
dataroot: data/town-train
version: v1.0-trainval
train_split: train
val_split: train_val
init_checkpoint: outputs/layouts-counterfactual-queue-head-only/best.pt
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
  decoder: yielding
  follow: queue
  leader_motion: predicted
  yielding_cap: leader_until_clear
  stop_calibration: true
