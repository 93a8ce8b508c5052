# configs/paired-finetune.yaml with the paired loss at 0.3 of its weight and one epoch less: that run met the
# demo's false-stop goal but lost town val accuracy (its last epoch the worst on train_val), so this asks
# whether a lighter paired term keeps the false stops and the accuracy. Its runs and figures:
# docs/experiments/2026-12-23-paired-loss-ablation.md. Make the data with configs/paired-finetune.yaml's command.
# Chosen before it ran: its last epoch (last.pt) is the candidate; shipped as the default only if every plain
# expectation of the shipped scenario files passes with it, its town val minADE_5 is within 1 % of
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
counterfactual_data: [data/town-train-counterfactuals-balanced]
paired_weight: 0.3
paired_overlap_weight: 0.3
pairs_per_step: 8
epochs: 3
batch_size: 32
lr: 0.0005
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
  decoder: latent
