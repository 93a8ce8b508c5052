"""`agent_recall`: random masking of the history frames of the selected agents (default: those interacting
with the focal agent), the paper's Table 3; a frame kept keeps its recorded values."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np

from dsl.context import EditContext, Located
from dsl.edit_ops import Edit, Selector, fraction_between_0_and_1, selector
from dsl.edits.registry import register, with_provenance
from dsl.edits.schema_parts import SELECTOR, op_schema, quantity
from dsl.selectors import select
from xhgp.data.scene import AgentState, Scene
from xhgp.graph_schema import INTERACTION_RADIUS_M


@dataclass(frozen=True, kw_only=True)
class AgentRecall(Edit):
    """Each history frame of the selected agents (None: those interacting with the focal agent) kept with
    probability `recall`."""

    op: ClassVar[str] = "agent_recall"
    perception: ClassVar[bool] = True
    schema: ClassVar[dict] = op_schema(
        "agent_recall",
        "mask history frames of agents interacting with the focal agent",
        {"recall": quantity("fraction", "probability that a history frame is kept"), "agents": SELECTOR},
        ("recall",),
    )
    recall: float
    agents: Selector | None = None

    @classmethod
    def parse(cls, spec: Mapping, at: Located, common: dict) -> AgentRecall:
        """The op of one validated `agent_recall` mapping (`Edit.parse`)."""
        return cls(**common, recall=fraction_between_0_and_1(spec, "recall", at), agents=selector(spec))


def interacting(scene: Scene) -> list[AgentState]:
    """The other agents within the interaction radius of the focal agent now."""
    return [a for a in scene.agents if np.hypot(*a.position) < INTERACTION_RADIUS_M]


@register(AgentRecall)
def agent_recall(scene: Scene, edit: AgentRecall, ctx: EditContext) -> Scene:
    p = edit.recall
    targets = (
        select(scene, edit.agents, ctx, ("agents",), allow_focal=False)
        if edit.agents is not None
        else interacting(scene)
    )
    rng = ctx.rng()
    ids = {id(a) for a in targets}
    agents, masked, frames, gone = [], 0, 0, 0
    for a in scene.agents:
        if id(a) not in ids:
            agents.append(a)
            continue
        keep = a.history_mask & (rng.uniform(size=len(a.history_mask)) < p)
        frames += int(a.history_mask.sum())
        masked += int(a.history_mask.sum() - keep.sum())
        if not keep.any():
            gone += 1  # nothing observed: the agent is not in the graph at all
            continue
        if np.array_equal(keep, a.history_mask):
            agents.append(a)  # every frame kept: the agent as it was
            continue
        # a missed frame is missing; the frames still observed keep what the tracker measured at them
        history = np.where(keep[:, None], a.history, 0.0)
        agents.append(replace(a, history=history, history_mask=keep, heading=np.where(keep, a.heading, 0.0)))
    out = replace(scene, agents=tuple(agents))
    return with_provenance(
        out,
        ctx,
        "agent_recall",
        f"recall {p:.3g}: masked {masked} of {frames} frames of "
        f"{len(targets)} agents; {gone} left unobserved",
    )
