"""Validating a document against the published JSON Schema, every problem at once, located and explained."""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable
from functools import cache
from pathlib import Path

import jsonschema

from xhgp.metrics.measures import one_spelling
from xhgp.problems import Problem, suggest
from xhgp.yaml_source import Source

FULL_MATCH = (
    "(?!\\n)"  # before a pattern's final $: the whole text, no trailing newline (Python's $ allows one)
)

SCHEMA_VERSION = 1
SCHEMA_FILE = f"scenario-{SCHEMA_VERSION}.schema.json"
SCHEMA_PATH = Path(__file__).resolve().parent / "schema" / SCHEMA_FILE  # shipped in the package


@cache
def schema(name: str = SCHEMA_FILE) -> dict:
    """A JSON Schema (draft 2020-12) shipped in the package: the scenario format by default."""
    return json.loads((SCHEMA_PATH.parent / name).read_text())


@cache
def _validator(name: str = SCHEMA_FILE) -> jsonschema.Draft202012Validator:
    # JSON Schema counts 7.0 (and 1e308) as an integer; a scenario's counts, ids and seeds must be whole numbers
    checker = jsonschema.Draft202012Validator.TYPE_CHECKER.redefine(
        "integer", lambda _, value: isinstance(value, int) and not isinstance(value, bool)
    )
    strict = jsonschema.validators.extend(jsonschema.Draft202012Validator, type_checker=checker)
    return strict(schema(name))


def _type_name(value: object) -> str:
    return {
        dict: "a mapping",
        list: "a list",
        str: "a string",
        bool: "a boolean",
        type(None): "nothing (null)",
    }.get(type(value), "a number" if isinstance(value, (int, float)) else type(value).__name__)


def _leaf_errors(error: jsonschema.ValidationError) -> list[jsonschema.ValidationError]:
    """For if/then, anyOf and allOf failures, the specific errors underneath (oneOf reported as such)."""
    if error.validator == "anyOf" and error.context:
        same_type = [e for e in error.context if e.validator not in ("type", "const", "enum")]
        if same_type and all(len(e.absolute_path) == len(error.absolute_path) for e in error.context):
            return [
                leaf for e in same_type for leaf in _leaf_errors(e)
            ]  # the alternative of the value's type
    if error.validator in ("anyOf", "allOf") and error.context:
        deepest = max(len(e.absolute_path) for e in error.context)
        picked = [e for e in error.context if len(e.absolute_path) == deepest]
        if error.validator == "anyOf" and deepest == len(error.absolute_path):
            return [error]  # no alternative got further than this value: report the value itself
        return [leaf for e in picked for leaf in _leaf_errors(e)]
    return [error]


def _describe(
    error: jsonschema.ValidationError, source: Source, remap: Callable[[tuple], tuple] | None = None
) -> Problem:
    path = tuple(error.absolute_path) if remap is None else remap(tuple(error.absolute_path))
    v, instance, sub = error.validator, error.instance, error.schema
    if v == "required":
        missing = error.message.split("'")[1]
        return source.problem(path, f"missing required key {missing!r}")
    if v == "additionalProperties":
        allowed = sorted(sub.get("properties", {}))
        extra = [k for k in instance if k not in sub.get("properties", {})]
        key = extra[0] if extra else "?"
        return source.problem(
            (*path, key),
            f"unknown key {key!r}",
            expected="one of " + ", ".join(allowed),
            suggestion=suggest(key, allowed),
        )
    if v in ("enum", "const"):
        options = sub["enum"] if v == "enum" else [sub["const"]]
        found = json.dumps(instance) if not isinstance(instance, (dict, list)) else _type_name(instance)
        hint = (
            (one_spelling(instance, tuple(map(str, options))) or suggest(instance, [str(o) for o in options]))
            if isinstance(instance, str)
            else None
        )
        return source.problem(
            path,
            "value not allowed",
            expected="one of " + ", ".join(map(str, options)),
            found=found,
            suggestion=hint,
        )
    if v == "type":
        wanted = sub["type"] if isinstance(sub["type"], list) else [sub["type"]]
        return source.problem(path, "wrong type", expected=" or ".join(wanted), found=_type_name(instance))
    if v == "oneOf":
        keys = [alt["required"][0] for alt in sub["oneOf"] if "required" in alt]
        given = [k for k in keys if isinstance(instance, dict) and k in instance]
        return source.problem(
            path, f"give exactly one of {', '.join(keys)}", found=", ".join(given) or "none"
        )
    if v == "anyOf":
        dims = [
            alt.get("x-dimension") for alt in sub["anyOf"] if isinstance(alt, dict) and "x-dimension" in alt
        ]
        expected = (
            f"a {dims[0]}: an SI number or a string with a unit, or a ${{param}}"
            if dims
            else (sub.get("description") or "one of the allowed forms")
        )
        return source.problem(path, "value not allowed", expected=expected, found=repr(instance))
    if v == "maxLength":
        return source.problem(
            path,
            f"longer than {sub['maxLength']} characters ({len(instance)})",
            expected=sub.get("description") or f"at most {sub['maxLength']} characters",
        )
    if v == "pattern":
        return source.problem(
            path,
            "badly formed",
            expected=sub.get("description") or f"to match {sub['pattern'].replace(FULL_MATCH, '')}",
            found=repr(instance),
        )
    return source.problem(path, error.message)


NOT_SUBSTITUTED = (
    "sweep",
    "sweep_mode",
    "search",
    "params",
    "extends",
    "seed",
)  # keys a sweep never fills in
_WHOLE_REF = re.compile(r"^\$\{[A-Za-z_][A-Za-z0-9_]*\}$")


def _non_finite(value: object, path: tuple, source: Source) -> list[Problem]:
    """NaN and infinite numbers anywhere (JSON Schema's bounds let NaN through: every comparison is false)."""
    if isinstance(value, float) and not math.isfinite(value):
        return [source.problem(path, "not a finite number", found=repr(value), expected="a finite number")]
    if isinstance(value, dict):
        return [p for k, v in value.items() for p in _non_finite(v, (*path, k), source)]
    if isinstance(value, list):
        return [p for i, v in enumerate(value) for p in _non_finite(v, (*path, i), source)]
    return []


def validate(
    source: Source, allow_refs: bool = False, only: set[tuple] | None = None, schema_file: str = SCHEMA_FILE
) -> list[Problem]:
    """Every schema problem of the document (an empty list when it is valid).

    With `allow_refs` (a file before its sweeps are expanded), a whole-value `${name}` is accepted wherever
    a value stands - a token, a lane id, a number: each variant is validated again after substitution, with
    the substituted, typed value. `only` limits a check to some parts - `("edits", 2)`, `("scene",)` - of a
    document whose other parts were already validated (a sweep validates only what it substituted)."""
    if not isinstance(source.data, dict):
        file, line, column = source.where(())
        return [  # an empty document has no position of its own: its first line is where it goes wrong
            Problem(
                file,
                line or 1,
                column or 1,
                (),
                "the file is a mapping of keys",
                expected="a mapping",
                found=_type_name(source.data),
            )
        ]
    if schema_file == SCHEMA_FILE and only is None and {"samples", "scenarios"} <= source.data.keys():
        return [
            source.problem(
                ("samples",),
                "this is a study file (samples: and scenarios:), not a scenario file",
                hint="run it with `xhgp cf study FILE`, or `xhgp cf faithfulness FILE` to score the edits "
                "against the re-simulated traffic, or `xhgp cf training-data FILE` to make counterfactual "
                "training samples of them",
            )
        ]
    document, remap = source.data, None
    if only is not None:
        document, remap = _parts(source.data, only)
    problems = (
        _non_finite(document, (), source)
        if remap is None
        else [
            source.problem(remap(p.path), p.message, expected=p.expected, found=p.found)
            for p in _non_finite(document, (), source)
        ]
    )
    seen = set()
    errors = _validator(schema_file).iter_errors(document)
    for error in sorted(errors, key=lambda e: list(map(str, e.absolute_path))):
        for leaf in _leaf_errors(error):
            if (
                allow_refs
                and isinstance(leaf.instance, str)
                and _WHOLE_REF.fullmatch(leaf.instance)
                and leaf.absolute_path
                and leaf.absolute_path[0] not in NOT_SUBSTITUTED
            ):
                continue
            p = _describe(leaf, source, remap)
            key = (p.path, p.message, p.expected)
            if key not in seen:
                seen.add(key)
                problems.append(p)
    return sorted(problems, key=lambda p: (p.file, p.line, p.column))


def _parts(data: dict, only: set[tuple]):
    """A document with just the given parts (and `version`), and the map of its paths back to `data`'s."""
    part = {"version": data.get("version", 1)}
    index: dict[str, list[int]] = {}
    for unit in sorted(only, key=str):
        key = unit[0]
        if len(unit) > 1 and isinstance(data.get(key), list):
            index.setdefault(key, []).append(unit[1])
        elif key in data:
            part[key] = data[key]
    for key, items in index.items():
        part[key] = [data[key][i] for i in sorted(set(items))]
        index[key] = sorted(set(items))

    def remap(path: tuple) -> tuple:
        if len(path) > 1 and path[0] in index and isinstance(path[1], int):
            return (path[0], index[path[0]][path[1]], *path[2:])
        return path

    return part, remap
