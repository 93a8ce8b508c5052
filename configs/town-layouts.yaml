# configs/town-interaction.yaml trained on two street layouts: the town (data/town-train) and a 3 x 4 grid
# without a roundabout and with a three-lane avenue (data/town-grid3x4, 60 train scenes). Validation and
# every lab measure stay on the town's own splits; the held-out layout (`xhgp synth --layout heldout`) is
# never trained on. Make the second town first:
#   xhgp synth --out data/town-grid3x4 --layout grid-3x4 --seed 21 --train-scenes 60 --train-val-scenes 0 \
#     --val-scenes 0 --mini-train-scenes 0 --mini-val-scenes 0
# Its runs and figures: docs/experiments/2026-12-21-street-layouts.md.
dataroot: data/town-train
version: v1.0-trainval
train_split: train
val_split: train_val
counterfactual_data: [data/town-train-counterfactuals]
extra_dataroots: [data/town-grid3x4]
epochs: 24
batch_size: 32
lr: 0.001
weight_decay: 0.01
lr_step_epochs: 6
lr_gamma: 0.5
bc_weight: 0.5
interaction_weight: 5.0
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
augment:
  lane_dropout: 0.4
  lane_recall_min: 0.6
  path_node_dropout: 0.1
  agent_dropout: 0.0
  history_noise: 0.3
  history_noise_std_m: 0.3
