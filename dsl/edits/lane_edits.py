"""Edits that remove lane nodes: `drop_lanes` (by id, radius, on the focal agent's recorded path, or drawn at
random away from it) and
`lane_recall` (each node kept with probability p, the paper's Table 3). Node ids are renumbered, edges to
removed nodes disappear, and the behaviour-cloning traversal is recomputed on what is left."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from dsl.context import EditContext
from dsl.edit_ops import DropLanes, LaneRecall, RandomLanes
from dsl.edits.registry import register, with_provenance
from dsl.selectors import resolve_agent
from xhgp.data.scene import LaneNode, Scene, Traversal
from xhgp.data.traversal import DEFAULT_TRAVERSAL, ground_truth_traversal


def keep_lanes(scene: Scene, keep: set[int]) -> Scene:
    """The Scene with only the lane nodes in `keep`, renumbered 0..n-1, traversal labels recomputed."""
    if keep >= {n.node_id for n in scene.lanes}:
        return scene  # nothing dropped: the same lanes, ids and labels
    kept = [n for n in scene.lanes if n.node_id in keep]
    new_id = {n.node_id: i for i, n in enumerate(kept)}
    lanes = tuple(
        LaneNode(
            new_id[n.node_id],
            n.source_token,
            n.poses,
            n.flags,
            tuple(new_id[s] for s in n.successors if s in new_id),
            tuple(new_id[p] for p in n.proximal if p in new_id),
            n.piece,
        )
        for n in kept
    )
    t = scene.traversal
    dropped = {n.node_id for n in scene.lanes} - keep
    initial = tuple(new_id[i] for i in t.initial_nodes if i in new_id)
    if not dropped & set(t.node_sequence) and initial:
        # no visited node was dropped: the labels are the same nodes under their new ids (each step's nearest
        # node was not a dropped one, so it stays the nearest among the nodes left)
        traversal = Traversal(
            initial,
            tuple(new_id[i] for i in t.node_sequence),
            tuple((new_id[a], new_id[b]) for a, b in t.edges),
        )
    else:
        traversal = ground_truth_traversal(lanes, scene.focal.future, scene.extent, DEFAULT_TRAVERSAL)
    return replace(scene, lanes=lanes, traversal=traversal)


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


def distance_to_recorded_path(points: np.ndarray, scene: Scene) -> np.ndarray:
    """[P] metres from each of `points` [P, 2] (agent frame) to the focal agent's recorded path: the polyline
    from its position now through its 12 future positions."""
    path = np.vstack([scene.focal.position[None], scene.focal.future])  # [13, 2]
    start, step = path[:-1], np.diff(path, axis=0)  # [S, 2]
    length2 = np.maximum((step**2).sum(1), 1e-12)
    along = np.clip(((points[:, None] - start[None]) * step[None]).sum(-1) / length2, 0.0, 1.0)  # [P, S]
    nearest = start[None] + along[..., None] * step[None]
    return np.hypot(*(points[:, None] - nearest).transpose(2, 0, 1)).min(axis=1)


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
