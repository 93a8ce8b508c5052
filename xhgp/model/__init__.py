"""The XHGP model: GRU encoders, heterogeneous object- and type-level attention, traversal policy, decoder."""

from xhgp.public_api import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(
    "xhgp.model",
    {
        "XHGP": "xhgp.model.xhgp",
        "ModelConfig": "xhgp.model.config",
        "load_checkpoint": "xhgp.model.checkpoint",
        "save_checkpoint": "xhgp.model.checkpoint",
        "export_checkpoint": "xhgp.model.checkpoint",
    },
)
