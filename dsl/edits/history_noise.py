"""`history_noise`: Gaussian noise on the history positions of the selected agents (default: every other
agent)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np

from dsl.context import EditContext, Located
from dsl.edit_ops import Edit, Selector, selector
from dsl.edits.registry import register, with_provenance
from dsl.edits.schema_parts import SELECTOR, op_schema, quantity
from dsl.selectors import select
from xhgp.data.scene import AgentState, Scene


@dataclass(frozen=True, kw_only=True)
class HistoryNoise(Edit):
    """Gaussian noise of `std` metres on the selected agents' (None: all others') history positions."""

    op: ClassVar[str] = "history_noise"
    perception: ClassVar[bool] = True
    schema: ClassVar[dict] = op_schema(
        "history_noise",
        "Gaussian noise on history positions",
        {"std": quantity("length", "standard deviation of the position noise"), "agents": SELECTOR},
        ("std",),
    )
    std: float
    agents: Selector | None = None

    @classmethod
    def parse(cls, spec: Mapping, at: Located, common: dict) -> HistoryNoise:
        """The op of one validated `history_noise` mapping (`Edit.parse`)."""
        std = at.quantity(spec, "std", "length")
        if std < 0:
            raise at.fail(("std",), "std must be >= 0", found=str(std))
        return cls(**common, std=std, agents=selector(spec))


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
