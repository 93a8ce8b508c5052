"""Which agent is in the way of each mode: the most frequent leader among a mode's sampled trajectories.

A batch's leaders come per distinct path (`ModelOutput.leaders`); each sampled trajectory has its path's
leaders and a mode. Per (graph, mode) the summary is the most frequent first agent in the way (the smallest
(node type, batch index) on a tie), the share of the mode's trajectories it leads, their mean gap, its speed
and predicted acceleration, and among those trajectories the most frequent binding agent, queue's end and
walker beyond the leader.
All graphs of a batch are summarised at once with array operations, not a loop per mode: the summary runs
on every prediction of a leader decoder (its cost: benchmarks/README.md, "The mode leaders summarised at
once").
"""

from __future__ import annotations

import numpy as np
import torch

from xhgp.graph_schema import PEDESTRIAN, VEHICLE
from xhgp.inference.prediction import ModeLeader
from xhgp.model.in_the_way import PathLeaders

NO_PAIR = -1  # the code of a (graph, mode) with no candidate pair


def leader_arrays(
    leaders: PathLeaders, paths_inverse: torch.Tensor, assignment: torch.Tensor, ptr: dict
) -> dict:
    """Per sampled trajectory [B, S]: its path's leader (`PathLeaders` of the batch's distinct paths; path of
    each trajectory: paths_inverse) as node type (0 vehicle, 1 pedestrian, -1 none) and batch index of that
    type, gap, speed and predicted acceleration (0 when leaders keep their speed), the binding leader's and
    the queue's end's type and index when the model follows them, the walker's beyond the leader when it
    sees them; and each trajectory's mode (assignment)."""
    path = _numpy(paths_inverse)
    vehicles = int(ptr[VEHICLE][-1])

    def kind_and_index(agents: torch.Tensor) -> tuple[np.ndarray, np.ndarray]:
        agent = _numpy(agents)[path]
        kind = np.where(agent < 0, -1, (agent >= vehicles).astype(int))
        return kind, np.where(kind == 1, agent - vehicles, agent)

    kind, index = kind_and_index(leaders.agent)
    arrays = {
        "kind": kind,
        "index": index,
        "gap": _numpy(leaders.gap)[path],
        "speed": _numpy(leaders.speed)[path],
        "acceleration": np.zeros(path.shape, np.float32)
        if leaders.acceleration is None
        else _numpy(leaders.acceleration)[path],
        "mode": _numpy(assignment),
    }
    if leaders.binding is not None:
        arrays["binding_kind"], arrays["binding_index"] = kind_and_index(leaders.binding.agent)
    if leaders.queue is not None:
        arrays["queue_kind"], arrays["queue_index"] = kind_and_index(leaders.queue.agent)
    if leaders.walker_agent is not None:
        arrays["walker_kind"], arrays["walker_index"] = kind_and_index(leaders.walker_agent)
    return arrays


def _numpy(t: torch.Tensor) -> np.ndarray:
    """`t` as a numpy array, wherever it lives."""
    return t.detach().cpu().numpy()


def mode_leaders(
    arrays: dict, ids_of: list[dict], ptr: dict, modes: int
) -> list[tuple[ModeLeader | None, ...]]:
    """Per graph of the batch, its ModeLeader per mode (None where at least half of the mode's trajectories,
    or all of them, have nobody in the way); ids_of: each graph's `node_ids`."""
    b = arrays["mode"].shape[0]
    group = (np.arange(b)[:, None] * modes + arrays["mode"]).ravel()  # [B * S] (graph, mode)
    groups = b * modes
    kind, index = arrays["kind"].ravel(), arrays["index"].ravel()
    in_mode = np.bincount(group, minlength=groups)
    without = np.bincount(group[kind < 0], minlength=groups)
    first_kind, first_index = _most_frequent_pair(group, kind, index, kind >= 0, groups)
    same = (kind == first_kind[group]) & (index == first_index[group]) & (kind >= 0)
    led = np.bincount(group[same], minlength=groups)
    mean = {
        name: np.bincount(group[same], weights=arrays[name].ravel()[same], minlength=groups)
        / np.maximum(led, 1)
        for name in ("gap", "speed", "acceleration")
    }
    others = {role: _other(arrays, role, group, same, groups) for role in ("binding", "queue", "walker")}

    out = []
    for g in range(b):
        leaders = []
        for k in range(modes):
            at = g * modes + k
            if in_mode[at] == 0 or without[at] * 2 >= in_mode[at]:
                leaders.append(None)
                continue
            agent = _agent_id(int(first_kind[at]), int(first_index[at]), g, ids_of[g], ptr)
            binding = _named(others["binding"], at, g, ids_of[g], ptr, (agent,))
            queue = _named(others["queue"], at, g, ids_of[g], ptr, (agent, binding))
            walker = _named(others["walker"], at, g, ids_of[g], ptr, (agent,))
            leaders.append(
                ModeLeader(
                    agent,
                    float(led[at] / in_mode[at]),
                    float(mean["gap"][at]),
                    float(mean["speed"][at]),
                    float(mean["acceleration"][at]),
                    binding,
                    queue,
                    walker,
                )
            )
        out.append(tuple(leaders))
    return out


def _most_frequent_pair(
    group: np.ndarray, kind: np.ndarray, index: np.ndarray, valid: np.ndarray, groups: int
) -> tuple[np.ndarray, np.ndarray]:
    """([groups] kind, [groups] index): the most frequent (kind, index) pair among the `valid` rows of each
    group, the smallest pair on a tie; (-1, -1) for a group with no valid row. kind and index are >= -1."""
    scale = int(index.max()) + 2 if index.size else 1  # pairs coded so that their order is the code's
    key = (kind + 1) * scale + index + 1
    span = int(key.max()) + 1 if key.size else 1
    code, counts = np.unique(group[valid].astype(np.int64) * span + key[valid], return_counts=True)
    owner = code // span
    order = np.lexsort((code, -counts, owner))  # per group: most frequent first, then the smallest pair
    lead = order[np.r_[True, owner[order][1:] != owner[order][:-1]]] if order.size else order
    pair = np.full(groups, NO_PAIR, dtype=np.int64)
    pair[owner[lead]] = code[lead] % span
    found = pair != NO_PAIR
    return np.where(found, pair // scale - 1, -1), np.where(found, pair % scale - 1, -1)


def _other(arrays: dict, role: str, group: np.ndarray, same: np.ndarray, groups: int) -> tuple | None:
    """The most frequent `role` leader ("binding", "queue", "walker") of each group's trajectories that share its
    first leader, as ([groups] kind, [groups] index), kind -1 where it is nobody; None where the model has
    no such leaders."""
    if f"{role}_kind" not in arrays:
        return None
    kind, index = arrays[f"{role}_kind"].ravel(), arrays[f"{role}_index"].ravel()
    return _most_frequent_pair(group, kind, index, same, groups)


def _named(other: tuple | None, at: int, g: int, ids: dict, ptr: dict, named: tuple) -> str | None:
    """The stable id of group `at`'s other leader, None where there is none or it is one of `named`."""
    if other is None or other[0][at] < 0:
        return None
    found = _agent_id(int(other[0][at]), int(other[1][at]), g, ids, ptr)
    return None if found in named else found


def _agent_id(kind: int, node: int, b: int, ids: dict, ptr: dict) -> str:
    """The stable id of batch agent `node` of `kind` (0 vehicle, 1 pedestrian) in graph `b`."""
    node_type = PEDESTRIAN if kind == 1 else VEHICLE
    return ids[node_type][node - int(ptr[node_type][b])]
