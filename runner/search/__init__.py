"""`xhgp cf search`: a falsification search over a scenario file's sweep parameters (docs/search.md)."""

from xhgp.public_api import lazy_exports

# optuna's TPE, CMA-ES and random samplers; grid: a regular grid's points enqueued as trials
SAMPLERS = ("tpe", "cmaes", "random", "grid")

__all__, __getattr__, __dir__ = lazy_exports(
    "runner.search",
    {
        "search_file": "runner.search.run_search",
        "SearchRequest": "runner.search.run_search",
        "SearchRun": "runner.search.run_search",
        "search_study": "runner.search.study_search",
        "StudySearchRun": "runner.search.study_search",
    },
)
