"""Single runs (`xhgp cf run`): a scenario file -> RunResult -> expectations, reports, figures, goldens."""

from xhgp.public_api import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(
    "runner.single",
    {
        "Runner": "runner.single.run",
        "run_file": "runner.single.run",
        "report_json": "runner.single.report",
        "validate_report": "runner.single.report",
        "text_summary": "runner.single.report_text",
        "markdown_summary": "runner.single.report_text",
    },
)
