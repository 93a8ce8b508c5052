"""Training and evaluating XHGP: the configuration, perception augmentation, the training loop, the
counterfactual samples it mixes in, and evaluation with the devkit's metrics."""

from xhgp.public_api import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(
    "xhgp.training",
    {
        "TrainConfig": "xhgp.training.config",
        "load_train_config": "xhgp.training.config",
    },
)
