# Cell G (configs/yielding-until-clear-queue-then-stop-head-finetune.yaml: the yielding decoder with the
# queue's end, its leader-motion head trained on the balanced counterfactuals, a stop head on the recorded
# traffic, every other weight xhgp-town's) with every weight trained for 6 epochs at a small learning rate
# on the recorded traffic alone, with the default's perception augmentation. Why: G was the most accurate
# cell on the demo town (0.821) with the stopped car at 55 % / 2.4 % of the probability near it, but it keeps
# xhgp-town's encoder, which lane recall costs almost twice what it costs the default's (Table 3, lanes 95 %:
# +39 % against +23 %); the same two heads on the default's weights
# (configs/layouts-counterfactual-queue-then-stop-head-finetune.yaml) kept the default's robustness and its
# poorer demo accuracy (0.910). The augmentation is what the default's robustness came from
# (docs/experiments/2026-12-21-agent-frame-dropout.md); the counterfactual data, which taught the earlier
# whole-model fine-tunes to stop where traffic does not, is left out; the learning rate starts at a fifth of
# the earlier whole-model fine-tunes' (each lost about 0.08 m on the town's val) and at twice the town
# recipe's last (1.25e-4), so that the weights move from G's rather than away from it.
# Run G's two configs first (to outputs/yielding-until-clear-queue-then-stop-head).
# Chosen before it ran: the epoch best on train_val (best.pt) is the candidate, judged by the rule in
# configs/layouts-counterfactual-queue-then-stop-head-finetune.yaml (fixed before that config and this one
# ran): it replaces xhgp-layouts-counterfactual as the default only if every plain expectation of the
# shipped scenario files passes with it; held-out MR_10 <= 0.393; Table 3 lanes 95 % <= +23.4 % and 80 % <=
# +100.6 %, agents 0 % within +9 %; town val minADE_5 <= 1.207 and MR_10 <= 0.310; demo minADE_5 <= 0.829 and
# minFDE_1 <= 5.03; false stops <= 8.2 % (demo) and <= 18.0 % (held-out); faithfulness-demo's stopped car
# >= 50 % of the simulated change at 6 s with <= 5 % of the probability within 0.5 m.
dataroot: data/town-train
version: v1.0-trainval
train_split: train
val_split: train_val
init_checkpoint: outputs/yielding-until-clear-queue-then-stop-head/best.pt
init_decoder: true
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
  agent_dropout: 0.15
  agent_recall_min: 0.0
  agent_dropout_on_counterfactuals: false
  history_noise: 0.15
  history_noise_std_m: 0.3
  agent_frame_dropout: 0.2
  agent_frame_recall_min: 0.2
