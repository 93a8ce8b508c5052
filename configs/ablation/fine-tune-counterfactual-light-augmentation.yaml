# configs/town-counterfactual-finetune.yaml with half the perception augmentation (lane dropout 0.15,
# agent dropout 0.15, history noise 0.15; recall ranges and the rest as there). The run with the full
# augmentation (docs/experiments/2026-12-20-fine-tune-counterfactual.md) lost val accuracy (minADE_5 1.245, MR_10 0.347) and the agent-recall
# sweep's route expectation; the ablation puts the accuracy cost on the augmentation. Chosen before it ran:
# its last epoch (last.pt) is the candidate, shipped as the default under the same conditions as there (every
# plain expectation of the shipped scenarios passes, val minADE_5 <= 1.202, better than the default on the
# stopped car's probability within 0.5 m and on Table 3's lanes 95 %).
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
  agent_dropout: 0.15
  agent_recall_min: 0.0
  agent_dropout_on_counterfactuals: false
  history_noise: 0.15
  history_noise_std_m: 0.3
