"""The counterfactual scenario DSL (YAML scenario files compiled onto Scenes)."""
