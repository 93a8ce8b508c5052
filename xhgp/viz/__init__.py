"""Figures: a prediction, a counterfactual against its factual, explanations, predictor comparisons, a
search, a study. Each takes data and result types and writes a PNG."""

from xhgp.public_api import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(
    "xhgp.viz",
    {
        "render_prediction": "xhgp.viz.prediction_view",
        "render_counterfactual": "xhgp.viz.counterfactual_view",
        "render_explanation": "xhgp.viz.explanation_view",
        "render_predictor_comparison": "xhgp.viz.predictor_comparison_view",
        "render_search": "xhgp.viz.search_view",
        "render_study_figure": "xhgp.viz.study_view",
    },
)
