"""XHGP: explainable heterograph motion prediction, its data and its counterfactual laboratory."""
