"""Tables that must agree are compared (in Scenic's style): the schema's enums against the registries."""

from __future__ import annotations

import json

from dsl.edits.registry import GRAPH_EDITS, SCENE_EDITS
from dsl.expectations import MANOEUVRE_NAMES, OF, QUANTITIES
from dsl.plausibility import DEFAULT_SEVERITY
from dsl.validate import schema
from xhgp.graph_schema import RELATIONS


def test_schema_ops_are_the_registered_edits():
    defs = schema()["$defs"]
    ops = {alt["properties"]["op"]["const"] for name, alt in defs.items() if name.startswith("op_")}
    assert ops == set(SCENE_EDITS) | set(GRAPH_EDITS)
    assert set(defs["edit"]["properties"]["op"]["enum"]) == ops
    branches = {b["if"]["properties"]["op"]["const"]: b["then"]["$ref"] for b in defs["edit"]["allOf"]}
    assert branches == {op: f"#/$defs/op_{op}" for op in ops}


def test_schema_relations_are_the_graph_edge_types():
    relation = schema()["$defs"]["op_drop_edges"]["properties"]["relation"]
    assert set(relation["enum"]) == set(RELATIONS)


def test_schema_checks_are_the_plausibility_checks():
    assert set(schema()["properties"]["checks"]["properties"]) == set(DEFAULT_SEVERITY)


def test_schema_quantities_are_the_expectation_quantities():
    props = schema()["$defs"]["expectation"]["properties"]
    assert set(props["quantity"]["enum"]) == set(QUANTITIES)
    assert tuple(props["of"]["enum"]) == OF
    assert set(props["manoeuvre"]["enum"]) == set(MANOEUVRE_NAMES)


def test_every_expectation_quantity_has_one_measure_of_its_kind():
    from runner.single.expect import PAIRWISE_MEASURES, SINGLE_MEASURES

    assert set(PAIRWISE_MEASURES) == {q for q, spec in QUANTITIES.items() if spec.pairwise}
    assert set(SINGLE_MEASURES) == {q for q, spec in QUANTITIES.items() if not spec.pairwise}


def test_what_quantities_need_of_a_predictor_names_quantities_and_capabilities():
    from runner.single.expect import QUANTITY_NEEDS
    from xhgp.inference import Capability

    assert set(QUANTITY_NEEDS) <= set(QUANTITIES)
    assert all(isinstance(c, Capability) for needs in QUANTITY_NEEDS.values() for c in needs)


def test_the_default_checkpoint_name_is_the_shipped_default():
    from xhgp.model.checkpoint import SHIPPED_CHECKPOINT
    from xhgp.names import DEFAULT_CHECKPOINT_NAME

    assert SHIPPED_CHECKPOINT.stem == DEFAULT_CHECKPOINT_NAME and SHIPPED_CHECKPOINT.is_file()


def test_the_docs_table_of_quantities_is_the_registry():
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "dsl.md").read_text()
    table = text[text.index("| quantity | arguments |") :].split("\n\n")[0].splitlines()[2:]
    rows = {line.split("|")[1].strip().strip("`"): line.split("|")[2] for line in table}
    assert set(rows) == set(QUANTITIES)
    for name, spec in QUANTITIES.items():
        for arg in (*spec.needs, *spec.allows):
            assert f"`{arg}`" in rows[name], f"docs/dsl.md: {name} does not list its argument {arg}"


def test_the_command_line_offers_the_registered_explanation_methods():
    from xhgp.explain import METHODS
    from xhgp.names import EXPLANATION_METHODS

    assert tuple(METHODS) == EXPLANATION_METHODS


def test_the_published_scenario_schema_holds_the_op_definitions_the_op_types_make():
    """Each op's file format is declared with its type (dsl/edits/<op>.py); `python -m dsl.edits.schema`
    writes them into the published schema, which must be what it writes, byte for byte."""
    from dsl.edits.schema import scenario_schema, schema_text
    from dsl.validate import SCHEMA_PATH

    published = SCHEMA_PATH.read_text()
    made = schema_text(scenario_schema(json.loads(published)))
    assert published == made, (
        "the op definitions changed: run `python -m dsl.edits.schema` and commit the file"
    )
    defs = json.loads(published)["$defs"]
    assert {k for k in defs if k.startswith("op_")} == {f"op_{op}" for op in SCENE_EDITS | GRAPH_EDITS}
