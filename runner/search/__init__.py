"""`xhgp cf search`: a falsification search over a scenario file's sweep parameters (docs/search.md)."""

SAMPLERS = ("tpe", "cmaes", "random", "grid")  # optuna's TPE, CMA-ES and random samplers; grid: enqueued points
