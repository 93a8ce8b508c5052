"""Explanations of one sample's prediction: which edges of its heterograph the prediction depends on.

Three methods, one registry (`METHODS`), one entry point (`explain`):
- `attention`: the model's own object- and type-level attention, propagated back from the read-out;
- `gnnexplainer`: PyG's GNNExplainer with a trajectory (ADE) loss, the decoder held fixed;
- `ig`: Integrated Gradients (Captum) over per-edge weights.
Every method returns an `Explanation` keyed by stable ids (lane `token:piece`, agent instance tokens).
"""

from xhgp.explain.explanation import EdgeImportance, Explanation
from xhgp.explain.frozen import FrozenSample
from xhgp.explain.registry import METHODS, explain, explain_frozen
from xhgp.explain.targets import Target

__all__ = ["METHODS", "EdgeImportance", "Explanation", "FrozenSample", "Target", "explain", "explain_frozen"]
