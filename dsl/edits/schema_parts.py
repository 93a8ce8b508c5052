"""The words an edit op's JSON Schema is written in: each op type declares its file format with these next to
its fields (`Edit.schema`), and `dsl.edits.schema` writes them into the published scenario schema."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

PARAM_REF = {"$ref": "#/$defs/param_ref"}  # a sweep parameter, ${name}
SELECTOR = {"$ref": "#/$defs/selector"}
AGENT_REFERENCE = {
    "type": "string",
    "description": "focal, the id of an inserted agent, or an instance token (or a unique prefix)",
    "minLength": 1,
}
FRAME = {
    "type": "string",
    "pattern": "^(global|focal|agent:.+)(?!\\n)$",
    "description": "global, focal (the agent frame) or agent:<id>",
}


def quantity(dimension: str, text: str, after: str = "") -> dict:
    """A number in SI units or a string with a unit of `dimension` (length, time, speed, angle, fraction), or
    a sweep parameter; described by `text`, the unit note, then `after`."""
    return {
        "anyOf": [
            {
                "type": ["number", "string"],
                "description": f"{text} ({dimension}: SI number or a string with a unit){after}",
                "x-dimension": dimension,
            },
            PARAM_REF,
        ]
    }


def closed(
    properties: Mapping[str, dict],
    required: Sequence[str] = (),
    description: str | None = None,
    **keywords: object,
) -> dict:
    """An object with exactly `properties` (no others), `required` among them, and further keywords."""
    out: dict = {"type": "object", "additionalProperties": False}
    if required:
        out["required"] = list(required)
    if description is not None:
        out["description"] = description
    out["properties"] = dict(properties)
    out.update(keywords)
    return out


def point(text_x: str = "x", text_y: str = "y", required: bool = False) -> dict:
    """(x, y) metres in a frame (default focal)."""
    return closed(
        {"x": quantity("length", text_x), "y": quantity("length", text_y), "frame": FRAME},
        ("x", "y") if required else (),
    )


WAYPOINTS = {
    "type": "array",
    "minItems": 2,
    "items": closed(
        {
            "t": quantity("time", "time relative to now on the 2 Hz grid"),
            "x": quantity("length", "x"),
            "y": quantity("length", "y"),
            "frame": FRAME,
        },
        ("t", "x", "y"),
    ),
}


def op_schema(
    op: str, description: str, properties: Mapping[str, dict], required: Sequence[str] = ()
) -> dict:
    """The definition of one edit op: its `op` name, an optional `note`, then its own keys."""
    return {
        "type": "object",
        "additionalProperties": False,
        "required": ["op", *required],
        "properties": {"op": {"const": op}, "note": {"type": "string"}, **properties},
        "description": description,
    }
