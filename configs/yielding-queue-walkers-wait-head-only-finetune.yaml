# configs/yielding-until-clear-queue-head-only-finetune.yaml with model.leader_waits_for_walkers: each vehicle
# leader stays behind the walker crossing beyond it until the walker has cleared (on the path and past its
# end), and where a walker leads, the car beyond it stays in front (xhgp/model/yielding_decoder.py,
# waited_for_walkers; in_the_way.WhoLeads). On the remade queue cell's weights with no training the rule moved
# nothing (docs/experiments/2026-12-24-leaders-that-wait-for-walkers.md); trained here with it, so that the
# leader-motion head learns the leaders' motion with the waits the rule explains taken out of it. Only that
# head is trained, every other weight xhgp-town's. Make the town (configs/town.yaml) and the balanced
# counterfactuals (configs/yielding-until-clear-queue-head-only-finetune.yaml's header). Then the stop head:
# configs/yielding-queue-walkers-wait-then-stop-head-finetune.yaml.
# Chosen before it ran: judged with its stop head, by that config's rule.
dataroot: data/town-train
version: v1.0-trainval
train_split: train
val_split: train_val
init_checkpoint: xhgp-town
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
  leader_waits_for_walkers: true
