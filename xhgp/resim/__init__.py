"""Re-simulation: an edited town scene run again in SUMO from its recorded state, for the focal agent's
counterfactual future (the bundle a synthesized town ships, the worker process, the client)."""

from xhgp.public_api import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(
    "xhgp.resim",
    {
        "Resimulator": "xhgp.resim.resimulate",
    },
)
