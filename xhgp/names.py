"""Names the command line offers as choices, kept where importing them costs nothing (no numpy, no torch);
tests/test_tables_agree.py checks each against the registry it names."""

from pathlib import Path

EXPLANATION_METHODS = ("attention", "gnnexplainer", "ig")  # xhgp.explain.METHODS
PHYSICS_PREDICTOR_NAMES = (
    "physics-cv",
    "physics-oracle",
)  # xhgp.inference.physics, as `--predictor` names them
# xhgp.model.checkpoint.SHIPPED_CHECKPOINT's stem: its goldens carry no suffix (MODEL.md's card; the other
# shipped checkpoints, `xhgp-town` among them, are named by their own stems)
DEFAULT_CHECKPOINT_NAME = "xhgp-layouts-counterfactual"


def shipped_checkpoint_names() -> tuple[str, ...]:
    """The names of the checkpoints shipped with the package (xhgp.model.checkpoint.shipped_checkpoints)."""
    return tuple(sorted(p.stem for p in (Path(__file__).resolve().parent / "checkpoints").glob("*.pt")))


def builtin_predictor_names() -> tuple[str, ...]:
    """The predictor names the lab knows without a user's module: shipped checkpoints and physics baselines."""
    return (*shipped_checkpoint_names(), *PHYSICS_PREDICTOR_NAMES)
