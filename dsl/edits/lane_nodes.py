"""What the lane edits share: a Scene keeping only some lane nodes (renumbered, the behaviour-cloning
traversal recomputed on what is left), and the distance of points from the focal agent's recorded path."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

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


def distance_to_recorded_path(points: np.ndarray, scene: Scene) -> np.ndarray:
    """[P] metres from each of `points` [P, 2] (agent frame) to the focal agent's recorded path: the polyline
    from its position now through its 12 future positions."""
    path = np.vstack([scene.focal.position[None], scene.focal.future])  # [13, 2]
    start, step = path[:-1], np.diff(path, axis=0)  # [S, 2]
    length2 = np.maximum((step**2).sum(1), 1e-12)
    along = np.clip(((points[:, None] - start[None]) * step[None]).sum(-1) / length2, 0.0, 1.0)  # [P, S]
    nearest = start[None] + along[..., None] * step[None]
    return np.hypot(*(points[:, None] - nearest).transpose(2, 0, 1)).min(axis=1)
