"""Names the command line offers as choices, kept where importing them costs nothing (no numpy, no torch);
tests/test_tables_agree.py checks each against the registry it names."""

EXPLANATION_METHODS = ("attention", "gnnexplainer", "ig")  # xhgp.explain.METHODS
DEFAULT_CHECKPOINT_NAME = (
    "xhgp-town"  # xhgp.model.checkpoint.SHIPPED_CHECKPOINT's stem: its goldens carry no suffix
)
