"""Running scenarios: factual vs counterfactual diffs, studies, golden files."""
