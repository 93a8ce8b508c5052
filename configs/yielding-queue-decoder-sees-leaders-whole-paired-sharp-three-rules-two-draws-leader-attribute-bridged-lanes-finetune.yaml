# configs/yielding-queue-decoder-sees-leaders-whole-paired-sharp-three-rules-two-draws-leader-attribute-whole-finetune.yaml
# (TDAW) with the lost lane nodes' gaps bridged (`model.bridge_lane_gaps_m: 45`, xhgp/model/lane_gaps.py) and
# trained under the lanes' half of the perception augmentation (lane dropout 0.15 with recall from [0.7, 1],
# one node of the recorded path dropped 0.1) beside TDAW's agent frame dropout, every weight, 3 epochs from
# twice the rate TDAW ran at (6.25e-5) (TDAWG). Why: on TDAW's weights with no training the bridging takes
# Table 3's lanes 95 % from +39.7 % to +16.9 % and 80 % from +208 % to +82 %
# (`benchmarks/investigations/lane_gaps.py`), and what is left is on the samples whose recorded path lost a
# node (start lost +1.33 m, a later node lost +1.98 m minADE_5): a model that never saw a bridged path reads
# a bridge it was not trained on. With the bridges in training, the behaviour-cloning target walks each bridge
# that carries the recorded path (`augment._walk_across_bridges`), so the policy learns to take them and the
# decoder to drive through them. The cells trained under lane augmentation without bridges (MODEL.md, K and
# the path-only cell) lost the demo town's accuracy (0.914-0.930): a cut path teaches the model to distrust
# its lanes; a bridged one should not have to.
# Chosen before it ran: the epoch best on train_val (best.pt) is the candidate; shipped as the default only
# if every plain expectation of the shipped scenario files passes with it, its town val minADE_5 is within 1 % of
# xhgp-town's (<= 1.202), its demo mini_val minADE_5 is no worse than xhgp-town's (<= 0.829), its
# probability on stopping for cars still moving at 6 s is at most 4 % on the demo's mini_val and 8 % on the
# held-out layout, and on faithfulness-demo's stopped car ahead it predicts at least 80 % of the simulated
# change at 6 s; every other figure of the goals is reported, met or not (docs/experiments/).
dataroot: data/town-train
version: v1.0-trainval
train_split: train
val_split: train_val
extra_dataroots: [data/town-seed2]
init_checkpoint: outputs/three-rules-two-draws-leader-attribute-whole/best.pt
init_decoder: true
counterfactual_data: [data/town-train-counterfactuals-balanced]
paired_weight: 1.0
paired_huber_delta_mps: 0.1
pairs_per_step: 8
epochs: 3
batch_size: 32
lr: 0.0000625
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
  decoder_sees_leaders: true
  silence_vehicles_behind: true
  vehicles_join_own_lanes: true
  silence_standing_vehicles_aside: true
  leader_sees_attribute: true
  bridge_lane_gaps_m: 45.0
augment:
  lane_dropout: 0.15
  lane_recall_min: 0.7
  path_node_dropout: 0.1
  agent_dropout_on_counterfactuals: false
  agent_frame_dropout: 0.2
  agent_frame_recall_min: 0.2
