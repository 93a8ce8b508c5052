"""Running scenarios: factual against counterfactual, with the re-simulated truth - one file (`Runner`), a
study over a split, faithfulness, counterfactual training data, a falsification search, explanations."""

from xhgp.public_api import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(
    "runner",
    {
        "Runner": "runner.single.run",
        "run_file": "runner.single.run",
        "RunResult": "runner.results",
        "VariantResult": "runner.results",
        "run_study": "runner.studies.study",
        "StudyResult": "runner.studies.study",
        "study_and_reports": "runner.studies.pipeline",
        "write_study": "runner.studies.report",
        "run_faithfulness": "runner.studies.faithfulness",
        "build_training_data": "runner.studies.training_data",
        "SearchRequest": "runner.search.run_search",
        "search_study": "runner.search.study_search",
    },
)
