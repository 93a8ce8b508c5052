"""What each edit of a scenario does to the world the sample was recorded in, as opposed to what the model
perceives of it: the input of re-simulation (runner/ground_truth.py).

World edits take an agent out, put one in, or change an agent's motion. Perception edits (lane_recall,
agent_recall, drop_lanes, history_noise, drop_edges) change only what the model sees: the world, and so
its true future, stays as recorded.
"""

from __future__ import annotations

from dataclasses import dataclass

from dsl.edit_ops import Edit
from dsl.edits import EDIT_TYPES
from dsl.edits.insert_agent import InsertAgent, Stopped
from xhgp.data.scene import AgentState, Scene

PERCEPTION_OPS = frozenset(op for op, op_type in EDIT_TYPES.items() if op_type.perception)


@dataclass(frozen=True)
class WorldChange:
    """One edit's effect on the world.

    edit: its index in `edits`; kind: "remove" (agents: the ids taken out), "insert" (inserted: the new
    agent, stopped: whether it stands still), "move" (agents: the ids whose motion changed), "perception"
    (what the model sees changed, not the world) or "none" (the edit changed nothing: an identity edit, or a
    selector with allow_empty that matched no agent)."""

    edit: int
    op: str
    kind: str
    agents: tuple[str, ...] = ()
    inserted: AgentState | None = None
    stopped: bool = False


def world_change(edit: Edit, before: Scene, after: Scene) -> WorldChange:
    """The effect of `edit` that turned `before` into `after`."""
    index, op = edit.index, edit.op
    if op in PERCEPTION_OPS:
        return WorldChange(index, op, "perception")
    old = {a.instance_token: a for a in before.agents}
    new = {a.instance_token: a for a in after.agents}
    if op == "remove_agents":
        removed = tuple(sorted(set(old) - set(new)))
        return WorldChange(index, op, "remove" if removed else "none", removed)
    if op == "insert_agent":
        (token,) = set(new) - set(old)
        stopped = isinstance(edit, InsertAgent) and isinstance(edit.motion, Stopped)
        return WorldChange(index, op, "insert", (token,), new[token], stopped)
    moved = [t for t, a in new.items() if t in old and a is not old[t]]
    if after.focal is not before.focal:
        moved.append("focal")
    return WorldChange(index, op, "move" if moved else "none", tuple(moved))
