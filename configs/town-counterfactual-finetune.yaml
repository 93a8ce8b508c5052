# the candidate default `xhgp-town-counterfactual-finetune` - configs/ablation/fine-tune-counterfactual.yaml
# (the shipped `xhgp-town` fine-tuned for 9 epochs, lr 5e-4 halved every 3, on the dense re-simulated
# counterfactual samples with perception augmentation), on samples made after the re-simulation keeps an
# inserted moving vehicle at its declared speed (training-data code version 3; before, SUMO sped the "slower
# car ahead" edits' cars up to the street's limit, so 3,122 of the 9,894 labels showed a car that did not
# stay slow). Chosen before it ran: its last epoch (last.pt) is the candidate, and it is shipped as the
# default only if every plain expectation of the shipped scenarios passes with it, its val minADE_5 is within
# 1 % of the default's (<= 1.202) and it beats the default on the stopped car's probability within 0.5 m and
# on Table 3's lanes 95 %; the other figures (MR_10, off-road, held-out) are reported, met or not (docs/experiments/).
# Make the counterfactual samples first (22 min with 2 workers):
#   xhgp cf training-data scenarios/training/counterfactuals-dense.yaml --variants-per-sample 2 --workers 2 --out data/town-train-counterfactuals-dense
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
  lane_dropout: 0.3
  lane_recall_min: 0.7
  path_node_dropout: 0.1
  agent_dropout: 0.3
  agent_recall_min: 0.0
  agent_dropout_on_counterfactuals: false
  history_noise: 0.3
  history_noise_std_m: 0.3
