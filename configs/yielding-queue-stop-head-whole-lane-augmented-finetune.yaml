# configs/yielding-queue-stop-head-whole-augmented-finetune.yaml with only the lane half of its perception
# augmentation (lane dropout 0.15 with recall from [0.7, 1], one node of the recorded path dropped 0.1; no
# agent dropout, frame dropout or history noise): every weight of cell G trained for 6 epochs from lr 2.5e-4.
# Why: with the whole augmentation that cell had Table 3's lanes 95 % at +16.7 % (the default +23.4 %, G
# +39 %) and lost the demo town's accuracy (0.936 against G's 0.821), as the default did (0.937);
# Table 3's lanes need only the lane half, and the agents' half (noise on every history, frames dropped)
# changes what the model sees of every car's speed (docs/experiments/2026-12-24-heads-on-the-default-and-
# whole-fine-tunes.md).
# Chosen before it ran: the epoch best on train_val (best.pt) is the candidate, judged by the rule in
# configs/layouts-counterfactual-queue-then-stop-head-finetune.yaml, as the cells beside it were.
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
augment:
  lane_dropout: 0.15
  lane_recall_min: 0.7
  path_node_dropout: 0.1
