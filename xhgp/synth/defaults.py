"""Defaults of the synthetic town that the command line shows (importing this costs nothing heavy)."""

DEFAULT_SCENES = {"train": 16, "train_val": 4, "val": 8, "mini_train": 8, "mini_val": 2}  # scenes per split
