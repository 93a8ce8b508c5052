"""Counterfactual ground truth: what the focal agent would really have done after the edit.

On the synthetic town the world edits of a variant (remove an agent, insert a vehicle or a pedestrian) are
applied to the simulation at the sample's time and the 6 s are simulated again (xhgp.resim.resimulate).
Perception edits change what the model sees, not the world, so their ground truth is the recorded future. An
edit that SUMO cannot express (an agent's changed past, a vehicle placed off its lanes, a pedestrian off the
footways and crossings) gives no ground truth, and the report says why; nothing falls back silently.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from dsl.compiler import CompiledVariant
from dsl.placement import _dir
from xhgp.data.scene import Scene
from xhgp.metrics.prediction_measures import manoeuvre, mode_speeds, nearest_lane
from xhgp.resim.resimulate import ResimQuery, Resimulator, SimulatedFuture, near_of, timestamp_step
from xhgp.resim.worker import FUTURE_STEPS
from xhgp.resim.world_edits import InsertPerson, InsertVehicle, RemoveAgent, WorldEdit
from xhgp.synth.resim_bundle import ResimBundle

SIMULATED, RECORDED, NONE = "simulated", "recorded", "none"
VTYPE_OF_CATEGORY = {
    "vehicle.car": "car",
    "vehicle.truck": "truck",
    "vehicle.bus.rigid": "bus",
    "vehicle.motorcycle": "moto",
    "vehicle.bicycle": "bike",
}
END_LANE_RADIUS_M = 3.0  # a future's end lane: the nearest lane node pose within this distance


@dataclass(frozen=True)
class GroundTruthPlan:
    """How a variant's true future is obtained: `source` simulated (with `edits`), recorded or none, and
    one line saying why."""

    source: str
    reason: str
    edits: tuple[WorldEdit, ...] = ()


def plan(c: CompiledVariant, bundle: ResimBundle | None) -> GroundTruthPlan:
    """What re-simulation a compiled variant needs, or why it needs none or can have none."""
    world = [w for w in c.world if w.kind not in ("perception", "none")]
    if not world:
        perceived = any(w.kind == "perception" for w in c.world)
        what = (
            "perception edits change what the model sees, not the world"
            if perceived
            else "no edit changes the world"
        )
        return GroundTruthPlan(RECORDED, f"{what}: the true future is the recorded one")
    if bundle is None:
        return GroundTruthPlan(
            NONE, "the dataroot has no re-simulation folder (xhgp-resim/, written by xhgp synth)"
        )
    edits: list[WorldEdit] = []
    for w in world:
        if w.kind == "move":
            return GroundTruthPlan(
                NONE, f"edits[{w.edit}] {w.op} changes an agent's past, which SUMO cannot replay"
            )
        if w.kind == "remove":
            for token in w.agents:
                sumo_id = bundle.sumo_id(token)
                if sumo_id is None:
                    return GroundTruthPlan(
                        NONE, f"edits[{w.edit}]: agent {token[:12]} is not a SUMO agent of this town"
                    )
                edits.append(RemoveAgent(sumo_id))
        elif w.kind == "insert":
            agent = w.inserted
            xy, yaw = _global_pose(c.base, agent.position, agent.current_heading)
            speed = 0.0 if w.stopped else float(agent.history[-1, 2])
            if agent.node_type == "pedestrian":
                edits.append(InsertPerson(f"xhgp-{agent.instance_token}", xy, yaw, speed, w.stopped))
                continue
            vtype = VTYPE_OF_CATEGORY.get(agent.category)
            if vtype is None:
                return GroundTruthPlan(
                    NONE,
                    f"edits[{w.edit}]: inserting a {agent.category} is not re-simulated "
                    f"(SUMO inserts the town's vehicle types: {', '.join(VTYPE_OF_CATEGORY)})",
                )
            edits.append(InsertVehicle(f"xhgp-{agent.instance_token}", vtype, xy, yaw, speed, w.stopped))
    perception = [w.op for w in c.world if w.kind == "perception"]
    note = f"; {', '.join(perception)} change only what the model sees" if perception else ""
    return GroundTruthPlan(
        SIMULATED, "re-simulated with " + ", ".join(sorted({w.op for w in world})) + note, tuple(edits)
    )


def _global_pose(scene: Scene, position: np.ndarray, heading: float) -> tuple[tuple[float, float], float]:
    """Map-frame (x, y) and yaw of an agent-frame position and heading."""
    a, b = scene.to_global(np.stack([position, position + _dir(heading)]))
    return (float(a[0]), float(a[1])), math.atan2(b[1] - a[1], b[0] - a[0])


@dataclass(frozen=True, eq=False)
class GroundTruth:
    """A variant's true counterfactual future of the focal agent.

    source: simulated | recorded | none; reason: one line; future: [12, 2] metres, agent frame (None when
    source is none); speed: [12] m/s over each 0.5 s step, from the positions as mode speeds are;
    recorded_speed: the same of the recorded future; manoeuvre / recorded_manoeuvre: straight, left, right
    or stop; end_lane / recorded_end_lane: the lane record its last point lies on (None when off lanes);
    agent_futures: when simulated, {instance token: [12, 2] metres, agent frame, NaN where the agent is not in
    the simulation} for every other agent of the edited Scene (a stopped inserted one stays put)."""

    source: str
    reason: str
    future: np.ndarray | None = None
    speed: np.ndarray | None = None
    recorded_speed: np.ndarray | None = None
    manoeuvre: str | None = None
    recorded_manoeuvre: str | None = None
    end_lane: str | None = None
    recorded_end_lane: str | None = None
    agent_futures: dict[str, np.ndarray] | None = None


def end_lane(scene: Scene, point: np.ndarray) -> str | None:
    """The lane record whose node poses come nearest to `point` [2] (agent frame), within END_LANE_RADIUS_M."""
    nearest = nearest_lane(scene, point)
    return nearest[0] if nearest is not None and nearest[1] < END_LANE_RADIUS_M else None


def ground_truth(
    plan_: GroundTruthPlan, base: Scene, sim: SimulatedFuture | None, focal_id: str | None
) -> GroundTruth:
    """The GroundTruth of one variant from its plan and, when simulated, the simulation's answer."""
    recorded = base.focal.future
    common = {
        "recorded_speed": mode_speeds(recorded[None])[0],
        "recorded_manoeuvre": manoeuvre(recorded),
        "recorded_end_lane": end_lane(base, recorded[-1]),
    }
    if plan_.source == NONE:
        return GroundTruth(NONE, plan_.reason, **common)
    if plan_.source == RECORDED:
        future = recorded
    else:
        if sim is None or sim.refused:
            return GroundTruth(
                NONE, f"SUMO refused the edit: {sim.refused if sim else 'no answer'}", **common
            )
        focal = sim.agents.get(focal_id or "")
        if focal is None or not np.isfinite(focal.xy).all():
            return GroundTruth(NONE, "the focal agent left the simulation within the horizon", **common)
        future = base.to_local(focal.xy)
    return GroundTruth(
        plan_.source,
        plan_.reason,
        future,
        mode_speeds(future[None])[0],
        manoeuvre=manoeuvre(future),
        end_lane=end_lane(base, future[-1]),
        **common,
    )


def ground_truths(
    compiled: list[CompiledVariant],
    bundles: dict[str, ResimBundle | None],
    resimulators: dict[str, Resimulator],
    progress: bool = False,
) -> list[GroundTruth]:
    """Every variant's ground truth; the simulated ones of one dataroot in one batch (one replay).

    bundles: {dataroot: its bundle or None}; resimulators: {dataroot: Resimulator}, filled as needed."""
    plans = [plan(c, bundles[c.dataset.dataroot]) for c in compiled]
    answers: dict[int, SimulatedFuture] = {}
    by_root: dict[str, list[int]] = {}
    for i, (c, p) in enumerate(zip(compiled, plans, strict=True)):
        if p.source == SIMULATED:
            by_root.setdefault(c.dataset.dataroot, []).append(i)
    for root, indices in by_root.items():
        if root not in resimulators:
            resimulators[root] = Resimulator(bundles[root])
        queries = [
            ResimQuery(
                str(i),
                timestamp_step(compiled[i].dataset.sample_timestamp(compiled[i].base.sample_token)),
                plans[i].edits,
                near_of(compiled[i].base),
                agents=_asked_for(compiled[i], bundles[root]),
            )
            for i in indices
        ]
        note = resimulators[root].release_note
        for i, answer in zip(indices, resimulators[root].run(queries, progress=progress), strict=True):
            answers[i] = answer
            if note:
                plans[i] = replace(plans[i], reason=f"{plans[i].reason} ({note})")
    out = []
    for i, (c, p) in enumerate(zip(compiled, plans, strict=True)):
        bundle = bundles[c.dataset.dataroot]
        focal_id = bundle.sumo_id(c.base.instance_token) if bundle else None
        truth = ground_truth(p, c.base, answers.get(i), focal_id)
        if truth.source == SIMULATED and p.source == SIMULATED:
            truth = replace(truth, agent_futures=agent_futures(c.scene, answers[i], bundle))
        out.append(truth)
    return out


def _sumo_id(token: str, bundle: ResimBundle) -> str:
    """The SUMO agent of an instance token: the town's, or `xhgp-<token>` for an inserted one."""
    return bundle.sumo_id(token) or f"xhgp-{token}"


def _asked_for(c: CompiledVariant, bundle: ResimBundle) -> tuple[str, ...]:
    """The SUMO agents whose futures a variant's ground truth reads: the focal agent's, and every other agent
    of the edited Scene (`agent_futures`)."""
    return (
        _sumo_id(c.base.instance_token, bundle),
        *(_sumo_id(a.instance_token, bundle) for a in c.scene.agents),
    )


def agent_futures(scene: Scene, sim: SimulatedFuture, bundle: ResimBundle) -> dict[str, np.ndarray]:
    """Every other agent's simulated future in `scene`'s agent frame ([12, 2] m, NaN where it is absent); an
    inserted agent is the SUMO agent `xhgp-<its id>`."""
    out = {}
    nan = np.full((FUTURE_STEPS, 2), np.nan)
    for agent in scene.agents:
        future = sim.agents.get(_sumo_id(agent.instance_token, bundle))
        out[agent.instance_token] = scene.to_local(future.xy) if future is not None else nan
    return out
