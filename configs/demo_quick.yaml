# A few minutes on the shipped demo town: trains on mini_train, validates on mini_val. For trying the loop.
train_split: mini_train
val_split: mini_val
limit_train: 512
limit_val: 128
epochs: 3
batch_size: 32
lr: 0.001
lr_step_epochs: 10
seed: 0
model:
  samples_train: 100
  samples_eval: 200
