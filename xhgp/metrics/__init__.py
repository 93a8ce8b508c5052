"""Every metric of the lab, one module per kind: displacement (training and validation), accuracy (the
devkit's minADE / minFDE / miss rate on one prediction), offroad (the devkit's off-road rate, light),
prediction_measures (speeds, manoeuvres, routes, clearance of one prediction) and explanation (fidelity
and sparsity of an explanation)."""
