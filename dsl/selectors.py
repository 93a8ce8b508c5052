"""Selecting agents of a Scene, and resolving references to one agent; binding errors name the candidates.

A reference is `focal`, the id of an inserted agent, or an instance token (or a unique prefix of one).
A selector's predicates all hold for what it matches (token, category glob, role, within, ahead_of / behind,
same_lane, on_focal_path, static - the last three select the complement when false - and `not`, a selector
whose matches are left out); then `nearest` keeps the N nearest to `nearest_to` (default the focal agent)
and `count` demands exactly N. Matching nothing is an error unless `allow_empty: true`.
"""

from __future__ import annotations

import fnmatch
from dataclasses import dataclass, field

import numpy as np

from dsl.context import EditContext
from xhgp.constants import wrap_angle
from xhgp.data.scene import AgentState, Scene
from xhgp.problems import DocumentPath, suggest

SAME_LANE_LATERAL_M = 2.0
ON_PATH_M = 2.0
STATIC_DISPLACEMENT_M = 0.5


def _all(scene: Scene) -> list[AgentState]:
    return [scene.focal, *scene.agents]


def describe(agent: AgentState, scene: Scene) -> str:
    d = float(np.hypot(*agent.position))
    name = "focal" if agent is scene.focal else agent.instance_token[:12]
    return f"{name} ({agent.category}, {d:.0f} m)"


def candidates(scene: Scene, limit: int = 8) -> str:
    others = sorted(scene.agents, key=lambda a: np.hypot(*a.position))[:limit]
    return ", ".join(describe(a, scene) for a in others) or "no other agents"


def resolve_agent(scene: Scene, ref: str, ctx: EditContext, rel: DocumentPath) -> AgentState:
    """The one agent that `ref` names."""
    if ref == "focal":
        return scene.focal
    exact = [a for a in scene.agents if a.instance_token == ref]
    if exact:
        return exact[0]
    prefixed = [a for a in scene.agents if a.instance_token.startswith(ref)]
    if len(prefixed) == 1:
        return prefixed[0]
    if len(prefixed) > 1:
        raise ctx.fail(
            rel,
            f"agent {ref!r} is ambiguous",
            expected="a longer prefix",
            found=", ".join(describe(a, scene) for a in prefixed[:6]),
        )
    ids = [a.instance_token for a in scene.agents]
    raise ctx.fail(
        rel,
        f"no agent {ref!r} in scene {scene.token[:16]}…",
        expected="focal, an inserted id or a token",
        found=f"candidates: {candidates(scene)}",
        suggestion=suggest(ref, [*ids, "focal"]),
    )


def _forward(agent: AgentState) -> np.ndarray:
    h = agent.current_heading
    return np.array([-np.sin(h), np.cos(h)])


_LANES: dict[int, tuple] = {}  # id(scene.lanes) -> (the lanes, kept alive so the id is theirs, _LanePoses)
_CACHE_LIMIT = 4096  # lane graphs, and poses asked of each (a sweep's variants share lanes and most poses)


@dataclass
class _LanePoses:
    """Every lane node's poses stacked ([P, 3]), where each node's run starts ([N]), the node ids ([N]), and
    the answers of `lane_nodes_at` so far ({(x, y, heading): node ids})."""

    poses: np.ndarray
    starts: np.ndarray
    ids: np.ndarray
    answers: dict = field(default_factory=dict)


def _lane_poses(scene: Scene) -> _LanePoses:
    held = _LANES.get(id(scene.lanes))
    if held is None or held[0] is not scene.lanes:
        nodes = [n for n in scene.lanes if len(n.poses)]
        poses = np.concatenate([n.poses for n in nodes]) if nodes else np.zeros((0, 3))
        starts = np.cumsum([0, *(len(n.poses) for n in nodes[:-1])]) if nodes else np.zeros(0, int)
        held = (
            scene.lanes,
            _LanePoses(poses, starts.astype(int), np.array([n.node_id for n in nodes], dtype=int)),
        )
        if len(_LANES) >= _CACHE_LIMIT:
            _LANES.clear()
        _LANES[id(scene.lanes)] = held
    return held[1]


def lane_nodes_at(scene: Scene, xy: np.ndarray, heading: float) -> list[int]:
    """Lane nodes under a pose: one of their poses within 2 m, with a heading within 45 deg (the nearest
    pose of each node decides, the first of equals)."""
    lanes = _lane_poses(scene)
    key = (float(xy[0]), float(xy[1]), float(heading))
    answer = lanes.answers.get(key)
    if answer is None:
        if len(lanes.answers) >= _CACHE_LIMIT:
            lanes.answers.clear()
        answer = lanes.answers[key] = _nodes_at(lanes, xy, heading) if len(lanes.ids) else []
    return list(answer)


def _nodes_at(lanes: _LanePoses, xy: np.ndarray, heading: float) -> list[int]:
    d = np.hypot(lanes.poses[:, 0] - xy[0], lanes.poses[:, 1] - xy[1])
    nearest = np.minimum.reduceat(d, lanes.starts)
    owner = np.repeat(np.arange(len(lanes.ids)), np.diff(np.append(lanes.starts, len(d))))
    at_min = np.flatnonzero(d == nearest[owner])
    _, first = np.unique(owner[at_min], return_index=True)
    k = at_min[first]  # per node, the first pose at its minimum distance (np.argmin's choice)
    dyaw = np.abs(wrap_angle(lanes.poses[k, 2] - heading))
    return [int(i) for i in lanes.ids[(nearest <= SAME_LANE_LATERAL_M) & (dyaw <= np.pi / 4)]]


def _lane_nodes_of(scene: Scene, agent: AgentState) -> list[int]:
    return lane_nodes_at(scene, agent.position, agent.current_heading)


def predecessors(scene: Scene) -> dict[int, list[int]]:
    """For each lane node, the nodes whose successor it is."""
    preds: dict[int, list[int]] = {}
    for node in scene.lanes:
        for s in node.successors:
            preds.setdefault(s, []).append(node.node_id)
    return preds


def _lane_corridor(scene: Scene, start: list[int], depth: int = 4) -> set[int]:
    """The lane ahead and behind: nodes reachable from `start` by successors only, or by predecessors only."""
    preds = predecessors(scene)
    seen = set(start)
    for step in (lambda i: scene.lanes[i].successors, lambda i: preds.get(i, [])):
        frontier = list(start)
        for _ in range(depth):
            frontier = [j for i in frontier for j in step(i) if j not in seen]
            seen.update(frontier)
    return seen


def select(
    scene: Scene, spec: dict, ctx: EditContext, rel: DocumentPath, allow_focal: bool = True
) -> list[AgentState]:
    """The agents matched by selector `spec` (at `rel` inside the edit), focal included only if named."""
    pool = _all(scene) if spec.get("role") == "focal" or spec.get("token") == "focal" else list(scene.agents)
    if "token" in spec:
        named = resolve_agent(scene, spec["token"], ctx, (*rel, "token"))
        pool = [a for a in pool if a is named]
    if "category" in spec:
        pool = [a for a in pool if fnmatch.fnmatchcase(a.category, spec["category"])]
    if spec.get("role") == "focal":
        pool = [a for a in pool if a is scene.focal]
    elif spec.get("role") == "other":
        pool = [a for a in pool if a is not scene.focal]
    if "within" in spec:
        ref = resolve_agent(scene, spec["within"].get("of", "focal"), ctx, (*rel, "within", "of"))
        radius = ctx.quantity(spec["within"], "distance", "length", rel=(*rel, "within"))
        pool = [a for a in pool if a is not ref and np.hypot(*(a.position - ref.position)) <= radius]
    for key, sign in (("ahead_of", 1.0), ("behind", -1.0)):
        if key in spec:
            ref = resolve_agent(scene, spec[key], ctx, (*rel, key))
            pool = [
                a
                for a in pool
                if a is not ref and sign * float((a.position - ref.position) @ _forward(ref)) > 0
            ]
    if "same_lane" in spec:
        ref = resolve_agent(scene, spec.get("ahead_of", spec.get("behind", "focal")), ctx, rel)
        corridor = _lane_corridor(scene, _lane_nodes_of(scene, ref))
        want = bool(spec["same_lane"])
        pool = [a for a in pool if bool(set(_lane_nodes_of(scene, a)) & corridor) == want]
    if "on_focal_path" in spec:
        path = np.concatenate([np.zeros((1, 2)), scene.focal.future])
        want = bool(spec["on_focal_path"])
        pool = [a for a in pool if (np.min(np.hypot(*(path - a.position).T)) <= ON_PATH_M) == want]
    if "static" in spec:
        limit = STATIC_DISPLACEMENT_M
        if isinstance(spec["static"], dict):
            limit = ctx.quantity(
                spec["static"], "max_displacement", "length", STATIC_DISPLACEMENT_M, (*rel, "static")
            )
        want = spec["static"] is not False
        pool = [a for a in pool if (_displacement(a) <= limit) == want]
    if "not" in spec:
        excluded = {id(a) for a in select(scene, {**spec["not"], "allow_empty": True}, ctx, (*rel, "not"))}
        pool = [a for a in pool if id(a) not in excluded]
    if "nearest" in spec:
        ref = resolve_agent(scene, spec.get("nearest_to", "focal"), ctx, (*rel, "nearest_to"))
        pool = sorted(
            (a for a in pool if a is not ref), key=lambda a: float(np.hypot(*(a.position - ref.position)))
        )
        pool = pool[: spec["nearest"]]
    if not pool and not spec.get("allow_empty", False):
        raise ctx.fail(
            rel,
            "the selector matches no agent",
            expected="at least one (or allow_empty: true)",
            found=f"agents in the scene: {candidates(scene)}",
        )
    if "count" in spec and len(pool) != spec["count"]:
        raise ctx.fail(
            (*rel, "count"),
            f"the selector matches {len(pool)} agents",
            expected=str(spec["count"]),
            found=", ".join(describe(a, scene) for a in pool[:6]) or "none",
        )
    if not allow_focal and any(a is scene.focal for a in pool):
        raise ctx.fail(rel, "this edit cannot act on the focal agent", expected="other agents")
    return pool


def _displacement(agent: AgentState) -> float:
    xy = agent.history[agent.history_mask, :2]
    return float(np.max(np.hypot(*(xy - agent.position).T))) if len(xy) else 0.0
