# Cell G (configs/yielding-until-clear-queue-then-stop-head-finetune.yaml) with only its path attention and
# its decoder's trajectory network trained, under the lanes' half of the perception augmentation (lane
# dropout 0.15 with recall from [0.7, 1], one node of the recorded path dropped 0.1): 6 epochs from lr 2.5e-4.
# Why: K (every weight of G trained under the same augmentation) has Table 3's lanes 95 % at +18 % (G +39 %)
# and loses the demo town's accuracy (0.930 against 0.821). Putting each group of K's weights alone into G
# (no training; docs/experiments/2026-12-24-lane-robustness-parts-and-walkers-beyond-the-leader.md) gave
# the robustness with the path attention's weights (lanes 95 % +24 %) and none with the lane encoder's or
# the policy's; the lane encoder's kept the demo's accuracy (0.809). So train the path's side of the
# decoder, keep the rest.
# Chosen before it ran: the epoch best on train_val (best.pt) is the candidate, judged by the rule in
# configs/layouts-counterfactual-queue-then-stop-head-finetune.yaml, as the cells beside it were.
dataroot: data/town-train
version: v1.0-trainval
train_split: train
val_split: train_val
init_checkpoint: outputs/yielding-until-clear-queue-then-stop-head/best.pt
init_decoder: true
train_only: [path_attention, decoder.mlp]
epochs: 6
batch_size: 32
lr: 0.00025
weight_decay: 0.01
lr_step_epochs: 2
lr_gamma: 0.5
bc_weight: 0.5
grad_clip: 10.0
flip_probability: 0.5
leader_motion_weight: 1.0
stop_weight: 1.0
seed: 0
model:
  hidden: 32
  layers: 2
  samples_train: 100
  samples_eval: 1000
  modes: 10
  residual: true
  path_heads: 32
  decoder: yielding
  follow: queue
  leader_motion: predicted
  yielding_cap: leader_until_clear
  stop_calibration: true
augment:
  lane_dropout: 0.15
  lane_recall_min: 0.7
  path_node_dropout: 0.1
