# configs/town-interaction.yaml (counterfactual data, augmentation, the interaction term on every sample at
# weight 5) plus the off-lane term (xhgp/model/off_lane.py): every sampled trajectory's distance beyond 2 m
# from the nearest lane pose of the un-augmented graph, at weight 5 - the interaction term alone pushed
# samples out of other agents' boxes and off the road (val OffRoadRate 0.045 -> 0.199, docs/experiments/2026-12-18-ablation-issue-18.md).
# Same data and augmentation, on a 12-epoch schedule (StepLR every 3): the 24 epochs of town-interaction.yaml
# take 2.4 batches/s here, about 4.3 min an epoch and 104 min in all, which with the extraction and the
# counterfactual samples passes the recipe's 2-hour budget. Make the town and the counterfactual samples
# first (see configs/town-counterfactual.yaml).
# Its runs and figures: docs/experiments/2026-12-18-ablation-issue-18.md.
dataroot: data/town-train
version: v1.0-trainval
train_split: train
val_split: train_val
counterfactual_data: [data/town-train-counterfactuals]
epochs: 12
batch_size: 32
lr: 0.001
weight_decay: 0.01
lr_step_epochs: 3
lr_gamma: 0.5
bc_weight: 0.5
interaction_weight: 5.0
off_lane_weight: 5.0
off_lane_margin_m: 2.0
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
