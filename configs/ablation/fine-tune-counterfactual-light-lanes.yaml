# configs/ablation/fine-tune-counterfactual-light-augmentation.yaml with agent dropout back at 0.3
# (lane dropout and history noise stay at 0.15). That run met the accuracy rule (val minADE_5 1.201) and failed
# two robustness expectations, one of them agent-recall-sweep's routes at recall 0.4 (route TV 0.102, at
# most 0.10); more agent dropout on the factual graphs asks whether it buys that back. The last epoch and the
# shipping rule of configs/town-counterfactual-finetune.yaml, fixed before it ran.
# Its runs and figures: docs/experiments/2026-12-20-fine-tune-remade-counterfactuals.md.
dataroot: data/town-train
version: v1.0-trainval
train_split: train
val_split: train_val
counterfactual_data: [data/town-train-counterfactuals-dense]
init_checkpoint: xhgp-town
epochs: 9
batch_size: 32
lr: 0.0005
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
  lane_dropout: 0.15
  lane_recall_min: 0.7
  path_node_dropout: 0.1
  agent_dropout: 0.3
  agent_recall_min: 0.0
  agent_dropout_on_counterfactuals: false
  history_noise: 0.15
  history_noise_std_m: 0.3
