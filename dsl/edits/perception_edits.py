"""Edits that degrade what the model observes: `agent_recall` (random masking of history frames of agents
interacting with the focal agent, the paper's Table 3: a frame kept keeps its recorded values) and `history_noise` (Gaussian position noise)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from dsl.context import EditContext
from dsl.edit_ops import AgentRecall, HistoryNoise
from dsl.edits.registry import register, with_provenance
from dsl.selectors import select
from xhgp.data.scene import AgentState, Scene
from xhgp.graph_schema import INTERACTION_RADIUS_M


def _interacting(scene: Scene) -> list[AgentState]:
    return [a for a in scene.agents if np.hypot(*a.position) < INTERACTION_RADIUS_M]


@register(AgentRecall)
def agent_recall(scene: Scene, edit: AgentRecall, ctx: EditContext) -> Scene:
    p = edit.recall
    targets = (
        select(scene, edit.agents, ctx, ("agents",), allow_focal=False)
        if edit.agents is not None
        else _interacting(scene)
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


@register(HistoryNoise)
def history_noise(scene: Scene, edit: HistoryNoise, ctx: EditContext) -> Scene:
    std = edit.std
    targets = select(scene, edit.agents, ctx, ("agents",)) if edit.agents is not None else list(scene.agents)
    if std == 0:  # no noise: the Scene as it was
        return with_provenance(scene, ctx, "history_noise", f"std 0 m on {len(targets)} agents' positions")
    ids = {id(a) for a in targets}
    rng = ctx.rng()

    def noisy(a: AgentState) -> AgentState:
        if id(a) not in ids:
            return a
        h = a.history.copy()
        h[:, :2] += np.where(a.history_mask[:, None], rng.normal(0.0, std, size=(len(h), 2)), 0.0)
        return replace(a, history=h)

    out = replace(scene, agents=tuple(noisy(a) for a in scene.agents))
    if id(scene.focal) in ids:
        out = replace(out, focal=noisy(scene.focal))
    return with_provenance(out, ctx, "history_noise", f"std {std:.3g} m on {len(targets)} agents' positions")
