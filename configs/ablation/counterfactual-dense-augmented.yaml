# the 4x counterfactual data (configs/ablation/counterfactual-dense.yaml) with perception
# augmentation aimed at its weak point - it leaned on perceived agents (all agents hidden: minADE_5 +75 %).
# Agent dropout hides agents of the factual graphs only (a re-simulated graph's label is the reaction to
# its agents), history noise on every graph, mild lane dropout (recall from [0.7, 1]). Same 12-epoch
# schedule as the run it is compared with.
# Its runs and figures: docs/experiments/2026-12-19-4x-data-augmentation.md.
dataroot: data/town-train
version: v1.0-trainval
train_split: train
val_split: train_val
counterfactual_data: [data/town-train-counterfactuals-dense]
epochs: 12
batch_size: 32
lr: 0.001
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
