"""The runner's result types: statuses are enums whose strings are the published report's, and results are
built by keyword only."""

from __future__ import annotations

import json

import pytest

from runner.results import ExpectationResult, ExpectationStatus, RunStatus, VariantResult
from runner.single.report import SCHEMA_PATH
from runner.studies.store import COLUMNS, ResultRow


def _schema_enum(schema: dict, key: str, sibling: str) -> list[str]:
    """The enum of `key` in the schema object that also has the property `sibling`."""
    found = []

    def walk(node):
        if isinstance(node, dict):
            props = node.get("properties", {})
            if key in props and sibling in props and "enum" in props[key]:
                found.append(props[key]["enum"])
            for v in node.values():
                walk(v)
        elif isinstance(node, list):
            for v in node:
                walk(v)

    walk(schema)
    assert len(found) == 1, f"{key} next to {sibling}: {len(found)} enums in the schema"
    return found[0]


def test_the_status_enums_are_the_published_schemas():
    schema = json.loads(SCHEMA_PATH.read_text())
    assert [s.value for s in ExpectationStatus] == _schema_enum(schema, "status", "threshold")
    assert [s.value for s in RunStatus] == _schema_enum(schema, "status", "provenance")


def test_a_status_given_as_its_string_becomes_the_enum_and_writes_as_the_string():
    row = ResultRow(sample="s", variant="factual", status="ok", minADE_5=1.0)
    assert row.status is RunStatus.OK
    assert json.dumps([row.status, ExpectationStatus.KNOWN_FAILURE]) == '["ok", "known failure"]'
    assert f"{RunStatus.FAILED}" == "failed"


def test_an_unknown_status_is_a_clear_error():
    with pytest.raises(ValueError, match="status: 'okay' is not one of ok, failed"):
        ResultRow(sample="s", variant="factual", status="okay")
    with pytest.raises(ValueError, match="'fine' is not one of passed, failed, known failure"):
        ExpectationResult(
            name="e", where="f.yaml:3", status="fine", description="", measured=None, threshold=""
        )


def test_results_are_built_by_keyword_only():
    with pytest.raises(TypeError):
        VariantResult("v", "label", {}, "token", (), (), {}, "failed", "boom")  # type: ignore[misc]
    with pytest.raises(TypeError):
        ResultRow("s", "factual", "ok")  # type: ignore[misc]
    failed = VariantResult(
        id="v",
        label="label",
        params={},
        token="token",
        provenance=(),
        warnings=(),
        edited_agents={},
        status=RunStatus.FAILED,
        error="boom",
    )
    assert failed.status == "failed" and failed.summary is None


def test_a_store_row_round_trips_through_its_columns():
    row = ResultRow(sample="s", variant="a/b", status=RunStatus.FAILED, error="no bicycle")
    values = tuple(getattr(row, c) for c in COLUMNS)
    assert ResultRow(**dict(zip(COLUMNS, values, strict=True))) == row
