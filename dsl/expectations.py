"""`expect:` - behavioural checks of a model written in the scenario file, parsed into typed `Expectation`s.

The schema checks the shape (keys, the quantity's name, which comparison); this module checks what the
schema cannot - units of the threshold, times on the 2 Hz grid within the 6 s horizon, which keys a
quantity needs - and reports each problem located at the expectation's own line. The runner evaluates them
(`runner.single.expect`). See docs/dsl.md, "Expectations".
"""

from __future__ import annotations

from dataclasses import dataclass, field

from dsl.units import UnitError, quantity
from xhgp.constants import FRAME_S, HORIZON_S
from xhgp.names import builtin_predictor_names
from xhgp.problems import DocumentPath, Problem
from xhgp.yaml_source import Source

OF = ("factual", "counterfactual", "change", "relative_change")
COMPARISONS = {"below": "<", "above": ">", "at_most": "<=", "at_least": ">=", "between": "in"}
MANOEUVRE_NAMES = ("straight", "left", "right", "stop", "turn")


@dataclass(frozen=True)
class QuantitySpec:
    """A quantity an expectation can read: the unit of its values, which arguments it needs, whether it
    compares the two predictions itself (`pairwise`: `of` does not apply)."""

    dimension: str  # units of the threshold: speed, length, fraction, count, or "" (no threshold)
    needs: tuple[str, ...] = ()
    allows: tuple[str, ...] = ()
    pairwise: bool = False
    description: str = ""
    measure: str = ""  # its name in the table of measures (xhgp.metrics.measures), `{k}` filled from `k`


QUANTITIES: dict[str, QuantitySpec] = {
    "mean_speed": QuantitySpec("speed", ("at",), description="probability-weighted mean speed at a time"),
    "slower_modes": QuantitySpec(
        "count", ("at",), pairwise=True, description="matched modes slower than their factual mode at a time"
    ),
    "route_probability": QuantitySpec(
        "fraction",
        ("lanes",),
        ("ending",),
        description="probability of routes through (or ending on) the chosen lanes",
    ),
    "manoeuvre_probability": QuantitySpec(
        "fraction", ("manoeuvre",), description="probability of the modes doing a manoeuvre"
    ),
    "min_ade": QuantitySpec(
        "length", ("k",), description="minADE_k against the recorded future", measure="minADE_{k}"
    ),
    "miss_rate": QuantitySpec(
        "fraction",
        ("k",),
        description="miss rate k (2 m) against the recorded future",
        measure="MissRate_{k}",
    ),
    "min_fde": QuantitySpec(
        "length", (), ("k",), description="minFDE_1 against the recorded future", measure="minFDE_{k}"
    ),
    "off_road_rate": QuantitySpec(
        "fraction", description="share of modes leaving the drivable area", measure="OffRoadRate"
    ),
    "clearance": QuantitySpec(
        "length",
        ("agents",),
        ("min_probability",),
        description="smallest distance of a mode to the chosen agents' boxes",
    ),
    "mass_moved": QuantitySpec(
        "fraction",
        pairwise=True,
        description="probability mass moved between matched modes",
        measure="mass_moved",
    ),
    "route_change": QuantitySpec(
        "fraction",
        pairwise=True,
        description="total-variation distance between the route distributions",
        measure="route_change",
    ),
    "identical_to_factual": QuantitySpec(
        "", pairwise=True, description="every number equal to the factual prediction"
    ),
    "simulated_min_ade": QuantitySpec(
        "length", ("k",), description="minADE_k against the re-simulated counterfactual future"
    ),
    "speed_change_agrees_with_simulation": QuantitySpec(
        "",
        ("at",),
        pairwise=True,
        description="the predicted change of mean speed at a time has the sign of the simulated change",
    ),
}
NO_THRESHOLD = frozenset({"identical_to_factual", "speed_change_agrees_with_simulation"})
K_VALUES = {"min_ade": (5, 10), "miss_rate": (5, 10), "min_fde": (1,), "simulated_min_ade": (1, 5, 10)}


@dataclass(frozen=True)
class Expectation:
    """One parsed expectation (or an `any` / `all` of several).

    args: the quantity's arguments in SI units (`at` in seconds, `k`, `lanes` / `agents` selector specs,
    `ending`, `manoeuvre`, `min_probability`); comparison: (name, value) with value in SI units or a
    (low, high) pair for `between`."""

    file: str
    line: int
    path: DocumentPath
    name: str
    quantity: str | None = None
    of: str = "counterfactual"
    args: dict = field(default_factory=dict)
    comparison: tuple[str, object] | None = None
    threshold_text: str = ""
    beyond_noise: bool | None = None
    known_failure: str | None = None
    known_failure_for: tuple[str, ...] = ()  # predictor names the known failure is declared for (empty: all)
    combine: str | None = None  # "any" or "all"
    parts: tuple[Expectation, ...] = ()

    @property
    def where(self) -> str:
        """`file:line` of the expectation in its scenario file."""
        return f"{self.file}:{self.line}"

    def describe(self) -> str:
        """One line saying what it checks (its quantity, arguments and bound, or its parts)."""
        if self.combine:
            return f"{self.combine} of: " + "; ".join(p.describe() for p in self.parts)
        bits = [self.quantity or "?"]
        if "at" in self.args:
            bits.append(f"at {self.args['at']:g} s")
        if "k" in self.args:
            bits.append(f"k={self.args['k']}")
        if "manoeuvre" in self.args:
            bits.append(self.args["manoeuvre"])
        text = " ".join(bits)
        if not QUANTITIES[self.quantity].pairwise:
            text = f"{self.of.replace('_', ' ')} of {text}"
        if self.comparison:
            text += f" {self.threshold_text}"
        if self.beyond_noise is not None:
            text += ", beyond the noise floor" if self.beyond_noise else ", within the noise floor"
        return text


def _fmt(value: float, dimension: str, relative: bool) -> str:
    if relative or dimension == "fraction":
        return f"{value * 100:g} %"
    unit = {"speed": " m/s", "length": " m", "count": ""}.get(dimension, "")
    return f"{value:g}{unit}"


def parse_expectations(source: Source) -> tuple[list[Expectation], list[Problem]]:
    """The file's expectations and every problem with them (the schema has already checked the shape)."""
    items = source.data.get("expect") or []
    problems: list[Problem] = []
    parsed = []
    for i, item in enumerate(items):
        e = _parse(source, item, ("expect", i), problems, top=True)
        if e is not None:
            parsed.append(e)
    return parsed, problems


def _builtin_spelled_otherwise(name: str) -> str | None:
    """The built-in predictor `name` means but does not spell (another case, stray spaces), else None; a
    user's predictor names itself, so any other name may be one."""
    builtin = builtin_predictor_names()
    if name in builtin:
        return None
    folded = {b.casefold(): b for b in builtin}
    return folded.get(name.strip().casefold())


def _parse(
    source: Source, item: dict, path: DocumentPath, problems: list[Problem], top: bool
) -> Expectation | None:
    file, line, _ = source.where(path)
    name = item.get("name") or ""
    known = item.get("known_failure") if top else None
    known_for = tuple(item.get("known_failure_for", ())) if top else ()
    for j, predictor in enumerate(known_for):
        near = _builtin_spelled_otherwise(predictor)
        if near:
            problems.append(
                source.problem(
                    (*path, "known_failure_for", j),
                    f"no predictor is named {predictor!r}: names match exactly",
                    suggestion=near,
                )
            )
    for key in ("known_failure", "known_failure_for"):
        if key in item and not top:
            problems.append(
                source.problem(
                    (*path, key),
                    f"{key} belongs to a top-level expectation",
                    suggestion="move it to the enclosing any / all",
                )
            )
    for combine in ("any", "all"):
        if combine in item:
            parts = [
                _parse(source, sub, (*path, combine, j), problems, top=False)
                for j, sub in enumerate(item[combine])
            ]
            if any(p is None for p in parts):
                return None
            exp = Expectation(
                file,
                line,
                path,
                name,
                combine=combine,
                parts=tuple(parts),
                known_failure=known,
                known_failure_for=known_for,
            )
            return exp if name else Expectation(**{**exp.__dict__, "name": exp.describe()})
    q = item["quantity"]
    spec = QUANTITIES[q]
    before = len(problems)
    args = _arguments(source, item, path, q, problems)
    of = item.get("of", "counterfactual")
    if spec.pairwise and "of" in item:
        problems.append(
            source.problem((*path, "of"), f"{q} compares the two predictions itself: 'of' does not apply")
        )
    comparison, text = _comparison(source, item, path, q, of, problems)
    beyond = item.get("beyond_noise")
    if beyond is not None and not spec.pairwise and of not in ("change", "relative_change"):
        problems.append(
            source.problem(
                (*path, "beyond_noise"),
                "the noise floor applies to a change",
                expected="of: change or relative_change",
            )
        )
    if len(problems) > before:
        return None
    exp = Expectation(file, line, path, name, q, of, args, comparison, text, beyond, known, known_for)
    return exp if name else Expectation(**{**exp.__dict__, "name": exp.describe()})


def _arguments(source: Source, item: dict, path: DocumentPath, q: str, problems: list[Problem]) -> dict:
    """The quantity's arguments (`at` on the 2 Hz grid, `k`, selectors, `min_probability`), checked."""
    spec = QUANTITIES[q]
    args: dict = {}
    for key in spec.needs:
        if key not in item:
            problems.append(source.problem(path, f"{q} needs {key!r}", expected=_needs_hint(key)))
    for key in ("at", "k", "lanes", "ending", "agents", "manoeuvre", "min_probability"):
        if key in item and key not in spec.needs + spec.allows:
            problems.append(
                source.problem(
                    (*path, key),
                    f"{q} takes no {key!r}",
                    expected=", ".join(spec.needs + spec.allows) or "no argument",
                )
            )
    if "at" in item:
        at = _time_on_grid(source, item["at"], (*path, "at"), problems)
        if at is not None:
            args["at"] = at
    if q in K_VALUES:
        k = item.get("k", K_VALUES[q][0])
        if k not in K_VALUES[q]:
            problems.append(
                source.problem((*path, "k"), f"{q} is reported for k in {list(K_VALUES[q])}", found=str(k))
            )
        args["k"] = k
    for key in ("lanes", "agents", "ending", "manoeuvre"):
        if key in item:
            args[key] = item[key]
    near = item.get("lanes", {}).get("near") if isinstance(item.get("lanes"), dict) else None
    if isinstance(near, dict):
        for key in ("x", "y", "distance"):
            try:
                quantity(near.get(key), "length")
            except UnitError as exc:
                problems.append(
                    source.problem((*path, "lanes", "near", key), str(exc), expected=exc.expected)
                )
    if "min_probability" in item:
        try:
            args["min_probability"] = quantity(item["min_probability"], "fraction")
        except UnitError as exc:
            problems.append(source.problem((*path, "min_probability"), str(exc), expected=exc.expected))
    return args


def _time_on_grid(source: Source, raw: object, path: DocumentPath, problems: list[Problem]) -> float | None:
    """`at:` in seconds, rounded onto the 2 Hz grid (a problem when outside the horizon or off the grid);
    None when it is not a time."""
    try:
        t = quantity(raw, "time")
    except UnitError as exc:
        problems.append(source.problem(path, str(exc), expected=exc.expected))
        return None
    steps = round(t / FRAME_S) if 0 < t <= HORIZON_S + 1e-9 else 0
    if not 0 < t <= HORIZON_S + 1e-9:
        problems.append(
            source.problem(
                path,
                "time outside the predicted horizon",
                expected=f"0 s < t <= {HORIZON_S:g} s",
                found=f"{t:g} s",
            )
        )
    elif steps < 1 or abs(t / FRAME_S - steps) > 1e-6:
        problems.append(
            source.problem(
                path,
                "times lie on the 2 Hz grid",
                expected="a multiple of 0.5 s",
                found=f"{t:g} s",
                suggestion=f"{max(steps, 1) * FRAME_S:g} s",
            )
        )
    return round(t / FRAME_S) * FRAME_S


def _comparison(
    source: Source, item: dict, path: DocumentPath, q: str, of: str, problems: list[Problem]
) -> tuple[tuple | None, str]:
    """(the comparison and its threshold in SI units, the threshold as text), or (None, "") for a quantity
    without one (or a problem)."""
    spec = QUANTITIES[q]
    comparisons = [c for c in COMPARISONS if c in item]
    if q in NO_THRESHOLD:
        if comparisons:
            problems.append(source.problem((*path, comparisons[0]), f"{q} takes no threshold"))
        return None, ""
    if len(comparisons) != 1:
        problems.append(
            source.problem(
                path,
                "give exactly one comparison",
                expected=", ".join(COMPARISONS),
                found=", ".join(comparisons) or "none",
            )
        )
        return None, ""
    key = comparisons[0]
    relative = of == "relative_change" and not spec.pairwise
    dimension = "fraction" if relative else spec.dimension
    raw = item[key]
    try:
        if key == "between":
            low, high = (_threshold(v, dimension) for v in raw)
            if low > high:
                raise UnitError(
                    f"between [{raw[0]}, {raw[1]}]: the low end is above the high end",
                    "[low, high] with low <= high",
                )
            return (
                key,
                (low, high),
            ), f"in [{_fmt(low, dimension, relative)}, {_fmt(high, dimension, relative)}]"
        value = _threshold(raw, dimension)
        return (key, value), f"{COMPARISONS[key]} {_fmt(value, dimension, relative)}"
    except UnitError as exc:
        problems.append(source.problem((*path, key), str(exc), expected=exc.expected, found=repr(raw)))
        return None, ""


def _threshold(value: object, dimension: str) -> float:
    if dimension == "count":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise UnitError(f"{value!r} is not a count", "a plain number")
        return float(value)
    return quantity(value, dimension)


def _needs_hint(key: str) -> str:
    return {
        "at": "at: a time such as 3 s",
        "k": "k: 5 or 10",
        "lanes": "lanes: {on_focal_path: true}, {last_on_focal_path: true}, {tokens: [...]} or {near: {x, y, distance}}",
        "agents": "agents: a selector such as {token: stopped_car}",
        "manoeuvre": "manoeuvre: straight, left, right, stop or turn",
    }[key]
