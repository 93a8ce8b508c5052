"""The counterfactual scenario DSL: YAML scenario and study files, validated, expanded into variants and
compiled onto Scenes (docs/dsl.md)."""

from xhgp.public_api import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(
    "dsl",
    {
        "load_document": "dsl.compose",
        "expand": "dsl.sweeps",
        "Variant": "dsl.sweeps",
        "Scenario": "dsl.scenario",
        "compile_file": "dsl.compiler",
        "compile_on": "dsl.compiler",
        "compile_variant": "dsl.compiler",
        "CompiledVariant": "dsl.compiler",
        "parse_expectations": "dsl.expectations",
        "Expectation": "dsl.expectations",
        "load_study": "dsl.study_file",
        "StudySpec": "dsl.study_file",
        "is_study_file": "dsl.study_file",
    },
)
