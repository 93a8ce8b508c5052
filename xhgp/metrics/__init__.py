"""Every metric of the lab, one module per kind: displacement (training and validation), accuracy (the
devkit's minADE / minFDE / miss rate on one prediction), offroad (the devkit's off-road rate, light),
prediction_measures (speeds, manoeuvres, routes, clearance of one prediction) and explanation (fidelity
and sparsity of an explanation)."""

from xhgp.public_api import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(
    "xhgp.metrics",
    {
        "Measure": "xhgp.metrics.measures",
        "MEASURES": "xhgp.metrics.measures",
        "measure": "xhgp.metrics.measures",
        "AccuracyScorer": "xhgp.metrics.accuracy",
        "FalseStops": "xhgp.metrics.false_stops",
        "displacement_metrics": "xhgp.metrics.displacement",
    },
)
