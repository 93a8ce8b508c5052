# configs/ablation/fine-tune-counterfactual.yaml at a fifth of its learning rate (1e-4, the
# default run's own rate in its last 8 epochs is 1.25e-4), to see how much of the fine-tune's gain a gentler
# step keeps and how much accuracy it gives up. There: the shipped default `xhgp-town` fine-tuned for 9 epochs
# on the recipe of configs/ablation/counterfactual-dense-augmented-24.yaml (the dense re-simulated
# counterfactual samples, agent dropout on factual graphs only, history noise, lane dropout). Training from
# scratch on that recipe took 94 min and lost accuracy to the default; a fine-tune keeps the default's 41 min
# as its first stage and adds about a third of that. Make the counterfactual samples first:
#   xhgp cf training-data scenarios/training/counterfactuals-dense.yaml --variants-per-sample 2 --workers 2 --out data/town-train-counterfactuals-dense
# Its runs and figures: docs/experiments/2026-12-20-fine-tune-counterfactual.md.
dataroot: data/town-train
version: v1.0-trainval
train_split: train
val_split: train_val
counterfactual_data: [data/town-train-counterfactuals-dense]
init_checkpoint: xhgp-town
epochs: 9
batch_size: 32
lr: 0.0001
weight_decay: 0.01
lr_step_epochs: 3
lr_gamma: 0.5
bc_weight: 0.5
interaction_weight: 0.0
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
  lane_dropout: 0.3
  lane_recall_min: 0.7
  path_node_dropout: 0.1
  agent_dropout: 0.3
  agent_recall_min: 0.0
  agent_dropout_on_counterfactuals: false
  history_noise: 0.3
  history_noise_std_m: 0.3
