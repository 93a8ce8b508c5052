# fine-tune-counterfactual-frame-dropout.yaml (the same recipe, seed and schedule) on two
# street layouts: the town's train split and a 3 x 4 grid without a roundabout and with a three-lane avenue
# (data/town-grid3x4, 60 train scenes, 10,569 samples). Validation and every lab measure stay on the town's own
# splits; the held-out layout (data/town-heldout) is never trained on, so its accuracy says what a second
# layout buys on streets not seen. Make the second town first:
#   xhgp synth --out data/town-grid3x4 --layout grid-3x4 --seed 21 --train-scenes 60 --train-val-scenes 0 \
#     --val-scenes 0 --mini-train-scenes 0 --mini-val-scenes 0
# Chosen before it ran: its last epoch (last.pt) is the candidate, shipped as the default under the same
# conditions as the one-layout run (every plain expectation of the 12 shipped scenario files passes, val
# minADE_5 <= 1.202, better than the default on the stopped car's probability within 0.5 m and on Table 3's
# lanes 95 %).
# Its runs and figures: docs/experiments/2026-12-21-street-layouts.md.
dataroot: data/town-train
version: v1.0-trainval
train_split: train
val_split: train_val
counterfactual_data: [data/town-train-counterfactuals-dense]
extra_dataroots: [data/town-grid3x4]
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
