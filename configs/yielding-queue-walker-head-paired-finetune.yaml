# configs/yielding-queue-walker-head-finetune.yaml (cell G with the walker head, only that head trained) with
# the paired counterfactual loss (weight 1, 8 pairs a step): the difference between the predicted and the
# re-simulated change of the expected speed at 2, 4 and 6 s of a factual sample and its counterfactual.
# Why: trained by the leader-motion loss alone, the head learned that a walker beyond a leader goes with the
# leader speeding up (+0.44 m/s^2 realised against +0.02 without one, on the balanced counterfactuals as on
# the town's recorded traffic: standing leaders at a crossing the walkers are clearing), and the prediction
# did not move (docs/experiments/2026-12-24-lane-robustness-parts-and-walkers-beyond-the-leader.md); the
# paired loss asks for the difference the inserted walker makes, which is what faithfulness measures.
# Chosen before it ran: the epoch best on train_val (best.pt) is the candidate, judged by the rule in
# configs/layouts-counterfactual-queue-then-stop-head-finetune.yaml, as the cells beside it were; the
# pedestrian's goal (>= 50 % of the simulated change, correlation >= 0.5) is reported, met or not.
dataroot: data/town-train
version: v1.0-trainval
train_split: train
val_split: train_val
init_checkpoint: outputs/yielding-until-clear-queue-then-stop-head/best.pt
init_decoder: true
train_only: [decoder.walker_ahead]
counterfactual_data: [data/town-train-counterfactuals-balanced]
paired_weight: 1.0
pairs_per_step: 8
epochs: 6
batch_size: 32
lr: 0.001
weight_decay: 0.01
lr_step_epochs: 2
lr_gamma: 0.5
bc_weight: 0.5
grad_clip: 10.0
flip_probability: 0.5
leader_motion_weight: 1.0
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
  leader_sees_walkers: true
