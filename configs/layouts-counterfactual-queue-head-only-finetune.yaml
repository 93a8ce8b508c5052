# configs/yielding-until-clear-queue-head-only-finetune.yaml (the queue's end, only the leader-motion head
# trained) on the default's weights (xhgp-layouts-counterfactual) instead of xhgp-town's. Why: on xhgp-town's
# weights that cell and its stop head (configs/yielding-until-clear-queue-then-stop-head-finetune.yaml) were
# better than the default on the demo town, the held-out layout, the false stops and the stopped car, but
# they keep xhgp-town's encoder, which Table 3's lane recall costs twice what it costs the default's
# (lanes 95 %: +45 % against +23 %). The default's encoder was trained with perception augmentation; this
# cell asks whether the two heads bring their gains to it. Make the town (configs/town.yaml) and:
#   xhgp cf training-data scenarios/training/counterfactuals-balanced.yaml --variants-per-sample 2 --workers 2 \
#       --out data/town-train-counterfactuals-balanced
# Its stop head: configs/layouts-counterfactual-queue-then-stop-head-finetune.yaml, whose comment holds the
# shipping rule (fixed before either ran).
dataroot: data/town-train
version: v1.0-trainval
train_split: train
val_split: train_val
init_checkpoint: xhgp-layouts-counterfactual
init_decoder: true
train_only: [decoder.leader_motion]
counterfactual_data: [data/town-train-counterfactuals-balanced]
epochs: 6
batch_size: 32
lr: 0.001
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
  follow: queue
  leader_motion: predicted
  yielding_cap: leader_until_clear
