"""`xhgp cf search`: a falsification search over a scenario file's sweep parameters (docs/search.md)."""

# optuna's TPE, CMA-ES and random samplers; grid: a regular grid's points enqueued as trials
SAMPLERS = ("tpe", "cmaes", "random", "grid")
