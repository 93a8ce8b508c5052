"""Training and evaluating XHGP: the configuration, perception augmentation, the training loop, the
counterfactual samples it mixes in, and evaluation with the devkit's metrics."""
