# configs/yielding-queue-stop-head-whole-augmented-finetune.yaml without its perception augmentation: every
# weight of cell G trained for 6 epochs at lr 2.5e-4 on the recorded traffic as it is. Why: that cell lost
# on the demo town what the default lost (minADE_5 0.936 against G's 0.821; the default 0.937) and the
# two share the augmentation; this run says whether the augmentation or a whole-model fine-tune itself
# costs it (docs/experiments/2026-12-24-heads-on-the-default-and-whole-fine-tunes.md).
# Chosen before it ran: the epoch best on train_val (best.pt) is the candidate, judged by the rule in
# configs/layouts-counterfactual-queue-then-stop-head-finetune.yaml, as that cell was.
dataroot: data/town-train
version: v1.0-trainval
train_split: train
val_split: train_val
init_checkpoint: outputs/yielding-until-clear-queue-then-stop-head/best.pt
init_decoder: true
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
