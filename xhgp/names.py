"""Names the command line offers as choices, kept where importing them costs nothing (no numpy, no torch);
tests/test_tables_agree.py checks each against the registry it names."""

EXPLANATION_METHODS = ("attention", "gnnexplainer", "ig")  # xhgp.explain.METHODS
# xhgp.model.checkpoint.SHIPPED_CHECKPOINT's stem: its goldens carry no suffix (MODEL.md: the default since
# 2026-12-21; `xhgp-town`, the default before, stays shipped under its name)
DEFAULT_CHECKPOINT_NAME = "xhgp-layouts-counterfactual"
