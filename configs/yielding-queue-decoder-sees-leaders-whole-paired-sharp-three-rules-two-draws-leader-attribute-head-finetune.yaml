# configs/yielding-queue-decoder-sees-leaders-whole-paired-sharp-three-rules-two-draws-recorded-stop-head-finetune.yaml
# (TDR) with its leader-motion head reading each leader's nuScenes attribute (`model.leader_sees_attribute`,
# a head that starts at nought) and only that head and the leader-motion head trained on (TDA). Why: a
# standing car's 2 s of history cannot say whether it will stay - on the town's train split 6 % of the
# standing vehicles annotated `vehicle.parked` have driven off 6 s later, 42 % of those annotated
# `vehicle.stopped` (benchmarks/investigations/standing_vehicles_by_attribute.py) - and TDR's head predicts
# the paper's inserted stopped car drives off at 0.18 m/s^2, so every likely mode creeps into its box.
# Weighting the counterfactual leaders up (TDRC, weight 4) halved that and cost the leader-removed figure;
# the attribute should tell the two apart instead. The balanced counterfactuals made again by this xhgp
# (their inserted stopped cars are `vehicle.parked`, `insert_agent`'s default), the counterfactual leaders
# weighing as the recorded ones, the paired loss as TD had it.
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
init_checkpoint: outputs/three-rules-two-draws-recorded-stop-head/best.pt
init_decoder: true
train_only: [decoder.leader_motion, decoder.leader_attribute]
counterfactual_data: [data/town-train-counterfactuals-balanced]
paired_weight: 1.0
paired_huber_delta_mps: 0.1
pairs_per_step: 8
epochs: 4
batch_size: 32
lr: 0.001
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
