"""`lane_recall`: each lane node kept with probability `recall` (the paper's Table 3); the nodes left are
renumbered and the behaviour-cloning traversal recomputed on them (`lane_nodes.keep_lanes`)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import ClassVar

from dsl.context import EditContext, Located
from dsl.edit_ops import Edit, fraction_between_0_and_1
from dsl.edits.lane_nodes import keep_lanes
from dsl.edits.registry import register, with_provenance
from dsl.edits.schema_parts import op_schema, quantity
from xhgp.data.scene import Scene


@dataclass(frozen=True, kw_only=True)
class LaneRecall(Edit):
    """Each lane node kept with probability `recall`."""

    op: ClassVar[str] = "lane_recall"
    perception: ClassVar[bool] = True
    schema: ClassVar[dict] = op_schema(
        "lane_recall",
        "keep each lane node with probability recall",
        {"recall": quantity("fraction", "probability that a lane node is kept")},
        ("recall",),
    )
    recall: float

    @classmethod
    def parse(cls, spec: Mapping, at: Located, common: dict) -> LaneRecall:
        """The op of one validated `lane_recall` mapping (`Edit.parse`)."""
        return cls(**common, recall=fraction_between_0_and_1(spec, "recall", at))


@register(LaneRecall)
def lane_recall(scene: Scene, edit: LaneRecall, ctx: EditContext) -> Scene:
    p = edit.recall
    keep = {
        n.node_id for n, u in zip(scene.lanes, ctx.rng().uniform(size=len(scene.lanes)), strict=True) if u < p
    }
    out = keep_lanes(scene, keep)
    return with_provenance(
        out, ctx, "lane_recall", f"recall {p:.3g}: kept {len(keep)} of {len(scene.lanes)} lane nodes"
    )
