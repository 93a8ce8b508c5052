"""`drop_lanes`: lane nodes removed by id, by radius, on the focal agent's recorded path, or drawn at random
away from it; node ids renumbered, edges to removed nodes gone, the traversal recomputed."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np

from dsl.context import EditContext, Located
from dsl.edit_ops import Edit
from dsl.edits.lane_nodes import distance_to_recorded_path, keep_lanes
from dsl.edits.registry import register, with_provenance
from dsl.edits.schema_parts import AGENT_REFERENCE, closed, op_schema, quantity
from dsl.selectors import resolve_agent
from xhgp.data.scene import Scene


@dataclass(frozen=True)
class LaneRadius:
    """Every lane node with a pose within `distance` metres of `around`."""

    around: str
    distance: float


@dataclass(frozen=True)
class RandomLanes:
    """`count` lane nodes drawn at random among those with every pose farther than `farther_than` metres from
    the focal agent's recorded path (its position now and its 6 s future)."""

    count: int
    farther_than: float


@dataclass(frozen=True, kw_only=True)
class DropLanes(Edit):
    """Lane nodes dropped by id, radius, on the focal path (`all`, or its first n nodes) and/or at random
    away from it."""

    op: ClassVar[str] = "drop_lanes"
    perception: ClassVar[bool] = True
    schema: ClassVar[dict] = op_schema(
        "drop_lanes",
        "drop lane nodes by id, by radius, on the focal agent's recorded path, or at random away from it",
        {
            "ids": {"type": "array", "items": {"type": "integer", "minimum": 0}, "minItems": 1},
            "radius": closed(
                {
                    "distance": quantity("length", "radius"),
                    "around": AGENT_REFERENCE,
                },
                ("distance",),
            ),
            "on_focal_path": {
                "anyOf": [
                    {"const": "all"},
                    closed({"first": {"type": "integer", "minimum": 1}}, ("first",)),
                ]
            },
            "random": closed(
                {
                    "count": {"type": "integer", "minimum": 1, "description": "how many lane nodes to drop"},
                    "farther_than": quantity(
                        "length",
                        "every pose of a drawn node lies farther than this from the focal agent's recorded path",
                        "; default 0 m",
                    ),
                },
                ("count",),
                "lane nodes drawn at random (seeded like every edit) among those away from the focal agent's"
                " recorded path (its position now and its 6 s future)",
            ),
        },
    )
    ids: tuple[int, ...] | None = None
    radius: LaneRadius | None = None
    on_focal_path: Literal["all"] | int | None = None
    random: RandomLanes | None = None

    @classmethod
    def parse(cls, spec: Mapping, at: Located, common: dict) -> DropLanes:
        """The op of one validated `drop_lanes` mapping (`Edit.parse`)."""
        if not any(k in spec for k in ("ids", "radius", "on_focal_path", "random")):
            raise at.fail((), "drop_lanes needs ids, radius, on_focal_path or random")
        radius = spec.get("radius")
        on = spec.get("on_focal_path")
        drawn = spec.get("random")
        return cls(
            **common,
            ids=tuple(int(i) for i in spec["ids"]) if "ids" in spec else None,
            radius=None
            if radius is None
            else LaneRadius(
                str(radius.get("around", "focal")),
                at.quantity(radius, "distance", "length", rel=("radius",)),
            ),
            on_focal_path=None if on is None else ("all" if on == "all" else int(on["first"])),
            random=None
            if drawn is None
            else RandomLanes(
                int(drawn["count"]),
                at.quantity(drawn, "farther_than", "length", default=0.0, rel=("random",)),
            ),
        )


@register(DropLanes)
def drop_lanes(scene: Scene, edit: DropLanes, ctx: EditContext) -> Scene:
    drop: set[int] = set()
    if edit.ids is not None:
        unknown = [i for i in edit.ids if i >= len(scene.lanes)]
        if unknown:
            raise ctx.fail(("ids",), f"no lane node {unknown[0]}", expected=f"ids 0..{len(scene.lanes) - 1}")
        drop |= set(edit.ids)
    if edit.radius is not None:
        centre = resolve_agent(scene, edit.radius.around, ctx, ("radius", "around")).position
        r = edit.radius.distance
        drop |= {n.node_id for n in scene.lanes if np.min(np.hypot(*(n.poses[:, :2] - centre).T)) <= r}
    if edit.on_focal_path is not None:
        seq = scene.traversal.node_sequence
        if not seq:
            raise ctx.fail(("on_focal_path",), "the focal agent has no recorded path on the lane graph")
        on = edit.on_focal_path
        drop |= set(seq if on == "all" else seq[:on])
    if edit.random is not None:
        drop |= _drawn_away_from_the_path(scene, edit.random, ctx)
    out = keep_lanes(scene, {n.node_id for n in scene.lanes} - drop)
    return with_provenance(out, ctx, "drop_lanes", f"dropped {len(drop)} of {len(scene.lanes)} lane nodes")


def _drawn_away_from_the_path(scene: Scene, drawn: RandomLanes, ctx: EditContext) -> set[int]:
    far = [
        n.node_id
        for n in scene.lanes
        if distance_to_recorded_path(n.poses[:, :2], scene).min() > drawn.farther_than
    ]
    if len(far) < drawn.count:
        raise ctx.fail(
            ("random",),
            f"{len(far)} lane nodes lie farther than {drawn.farther_than:g} m from the focal agent's recorded "
            f"path, {drawn.count} asked",
            expected=f"count at most {len(far)}, or a smaller farther_than",
        )
    return {int(i) for i in ctx.rng().choice(far, size=drawn.count, replace=False)}
