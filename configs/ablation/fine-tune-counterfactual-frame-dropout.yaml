# the half-augmentation fine-tune (fine-tune-counterfactual-light-augmentation.yaml) plus agent frame
# dropout. That run failed the agent-recall sweep's "missing agent frames barely move the routes" at recall
# 0.4 (route TV 0.102, at most 0.10). The sweep masks single history frames of the other agents, which no
# augmentation did before (agent dropout removes whole agents): a model that reacts to agents met gappy
# histories only at test time. Here 20 % of the graphs lose frames of their other agents, each kept with a
# recall from [0.2, 1] (the sweep's lowest recall is 0.2); counterfactual graphs keep each agent's most recent
# frame. Chosen before it ran: its last epoch (last.pt) is the candidate, shipped as the default under the same
# conditions as there (every plain expectation of the 12 shipped scenario files passes, val minADE_5 <= 1.202,
# better than the default on the stopped car's probability within 0.5 m and on Table 3's lanes 95 %).
# Its runs and figures: docs/experiments/2026-12-21-agent-frame-dropout.md.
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
  agent_frame_dropout: 0.2
  agent_frame_recall_min: 0.2
