"""Studies over a split (`xhgp cf study`, `cf faithfulness`, `cf training-data`): workers, executors, the
result store, aggregation with bootstrap intervals, reports."""

from xhgp.public_api import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(
    "runner.studies",
    {
        "run_study": "runner.studies.study",
        "StudyResult": "runner.studies.study",
        "study_and_reports": "runner.studies.pipeline",
        "write_study": "runner.studies.report",
        "write_studies": "runner.studies.report",
        "run_faithfulness": "runner.studies.faithfulness",
        "build_training_data": "runner.studies.training_data",
        "make_executor": "runner.studies.executors",
    },
)
