"""The scenario schema's edit definitions, made from the op types: `$defs.edit` (the `op` dispatcher) and one
`$defs.op_<name>` per registered op (`Edit.schema`). The published file stays one file for editors; this
writes its op definitions and a test holds the file equal to what this makes.

    python -m dsl.edits.schema          # rewrite dsl/schema/scenario-1.schema.json's op definitions
"""

from __future__ import annotations

import json

import dsl.edits  # noqa: F401  (registers every op)
from dsl.edits.registry import EDIT_TYPES
from dsl.validate import SCHEMA_PATH


def edit_definitions() -> dict[str, dict]:
    """{"edit": the dispatcher on `op`, "op_<name>": each op's definition}, ops in registration order."""
    names = sorted(EDIT_TYPES)
    dispatcher = {
        "type": "object",
        "required": ["op"],
        "properties": {"op": {"enum": names}},
        "allOf": [
            {"if": {"properties": {"op": {"const": name}}}, "then": {"$ref": f"#/$defs/op_{name}"}}
            for name in names
        ],
    }
    return {"edit": dispatcher, **{f"op_{name}": op.schema for name, op in EDIT_TYPES.items()}}


def scenario_schema(published: dict) -> dict:
    """`published` (the scenario schema) with its edit definitions made anew, in the same place."""
    made = edit_definitions()
    defs: dict[str, dict] = {}
    for key, value in published["$defs"].items():
        if key == "edit":
            defs.update(made)
        elif not key.startswith("op_"):
            defs[key] = value
    return {**published, "$defs": defs}


def schema_text(schema: dict) -> str:
    """The published form of a schema: two-space JSON, non-ASCII kept, one final newline."""
    return json.dumps(schema, indent=2, ensure_ascii=False) + "\n"


if __name__ == "__main__":
    SCHEMA_PATH.write_text(schema_text(scenario_schema(json.loads(SCHEMA_PATH.read_text()))))
    print(f"wrote {SCHEMA_PATH}")
