"""What the edit ops of a scenario file share: the `Edit` base class, the values several ops hold (points,
waypoints, an inserted agent's placement), and the parsing helpers that turn a validated mapping into them.

Each op - its type, its parsing, its application and its JSON Schema - lives in one module of `dsl.edits`
(`dsl.edits.registry` lists them). An op is parsed once from the validated mapping of one variant (its sweep
values substituted), every quantity in SI units (metres, seconds, radians, m/s, fractions), every check that
needs no Scene done then with a located problem. What needs the Scene - which agent a reference or a
selector names, a frame's origin, where a lane walk ends - is resolved when the edit is applied. Agent
selectors stay the validated read-only mappings of the file (`Selector`): a small query language that
`dsl.selectors` evaluates against a Scene, shared with the expectations. An edit's path (`("edits", i)`)
locates what goes wrong later too.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import ClassVar, Literal

from dsl.context import Located
from dsl.location import Location
from xhgp.constants import HORIZON_S, history_times
from xhgp.problems import DocumentPath

Selector = Mapping[str, object]  # a validated agent selector (dsl.selectors), read-only
Frame = str  # "focal" (the agent frame), "global" or "agent:<id>"
CROSSWALK_SEARCH_M = 40.0  # on_crosswalk's default `within`, metres


@dataclass(frozen=True)
class Point:
    """A position or displacement (x, y) metres in `frame`."""

    x: float
    y: float
    frame: Frame = "focal"


@dataclass(frozen=True)
class Waypoint:
    """Where an agent is at time t (s, 0 = now): (x, y) metres in `frame`."""

    t: float
    x: float
    y: float
    frame: Frame = "focal"


# --- placements of an inserted agent (exactly one), then a sideways offset ---


@dataclass(frozen=True)
class AtPose:
    """At (x, y) metres, heading yaw rad, in `frame`."""

    x: float
    y: float
    yaw: float
    frame: Frame


@dataclass(frozen=True)
class AlongFrom:
    """`distance` metres ahead of (forward) or behind an agent, along its lane or straight on."""

    agent: str
    distance: float
    forward: bool
    along: Literal["lane", "straight"]

    @property
    def key(self) -> str:
        return "ahead_of" if self.forward else "behind"


@dataclass(frozen=True)
class OnPathOf:
    """On an agent's recorded future at time `at` s (the focal agent's: the only recorded future)."""

    agent: str
    at: float


@dataclass(frozen=True)
class OnCrosswalk:
    """On the first crosswalk within `within` metres along the agent's lane ahead, walking across from
    `side`."""

    agent: str
    within: float
    side: Literal["right", "left"]


@dataclass(frozen=True)
class Placement:
    """Where an inserted agent stands now; lateral_offset metres to the left of its heading."""

    where: AtPose | AlongFrom | OnPathOf | OnCrosswalk
    lateral_offset: float = 0.0


@dataclass(frozen=True, kw_only=True)
class Edit:
    """What every edit op has: its index in `edits:` and where it stands in its file; each op class adds its
    `op` name, whether it only changes what the model perceives, its file format (`schema`, a JSON Schema
    definition) and `parse`."""

    op: ClassVar[str]
    perception: ClassVar[bool] = False  # changes only what the model perceives, not the world (dsl.world)
    schema: ClassVar[dict]
    index: int
    location: Location

    @property
    def path(self) -> DocumentPath:
        """Its path in the document, for problems located at the edit or below it."""
        return ("edits", self.index)

    @classmethod
    def parse(cls, spec: Mapping, at: Located, common: dict) -> Edit:
        """The op of one validated mapping `spec` of its kind; `common` holds index and location. Raises
        EditFailed with its problem recorded in `at`."""
        raise NotImplementedError(cls.__name__)


# --- parsing helpers shared by the ops ---


def selector(spec: Mapping, key: str = "agents") -> Selector | None:
    """The read-only selector under `key`, None when the mapping has none."""
    return MappingProxyType(spec[key]) if key in spec else None


def fraction_between_0_and_1(spec: Mapping, key: str, at: Located, default: float | None = None) -> float:
    """The fraction under `key` (or `default`), refused outside [0, 1]."""
    value = at.quantity(spec, key, "fraction", default)
    if not 0.0 <= value <= 1.0:
        raise at.fail((key,), f"{key} must be between 0 and 1", found=str(value))
    return value


def point(spec: Mapping, at: Located, rel: DocumentPath, default: float | None = None) -> Point:
    """The (x, y, frame) mapping `spec` at `rel` as a Point, metres."""
    return Point(
        at.quantity(spec, "x", "length", default, rel),
        at.quantity(spec, "y", "length", default, rel),
        str(spec.get("frame", "focal")),
    )


def future_time(spec: Mapping, key: str, at: Located, rel: DocumentPath) -> float:
    """The grid time under `key` at `rel`, refused outside the recorded future (0 s, 6 s]."""
    t = at.grid_time(spec, key, rel=rel)
    if not 0.0 < t <= HORIZON_S:
        raise at.fail(
            (*rel, key), "time outside the recorded future", expected="0 s < t <= 6 s", found=f"{t} s"
        )
    return t


def waypoints(items: list, at: Located, rel: DocumentPath) -> tuple[Waypoint, ...]:
    """Waypoints in file order; their times must differ and cover the history (-2 s to 0 s)."""
    parsed = tuple(
        Waypoint(
            at.quantity(wp, "t", "time", rel=(*rel, i)),
            at.quantity(wp, "x", "length", rel=(*rel, i)),
            at.quantity(wp, "y", "length", rel=(*rel, i)),
            str(wp.get("frame", "focal")),
        )
        for i, wp in enumerate(items)
    )
    ts = sorted(w.t for w in parsed)
    if any(b - a <= 0 for a, b in itertools.pairwise(ts)):
        raise at.fail(rel, "waypoint times must differ", found=str(ts))
    if ts[0] > history_times()[0] + 1e-9 or ts[-1] < 0.0 - 1e-9:
        raise at.fail(
            rel,
            "waypoints must cover the history",
            expected="times from -2 s to 0 s",
            found=f"{ts[0]} s to {ts[-1]} s",
        )
    return parsed
