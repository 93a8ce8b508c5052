"""The synthetic town: a SUMO simulation exported in nuScenes format."""

from xhgp.public_api import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(
    "xhgp.synth",
    {
        "synthesize": "xhgp.synth.pipeline",
        "SynthSettings": "xhgp.synth.pipeline",
    },
)
