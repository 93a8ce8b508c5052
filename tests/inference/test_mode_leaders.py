"""The batched mode-leader summary against its definition, one mode at a time, on random leaders."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from xhgp.graph_schema import PEDESTRIAN, VEHICLE
from xhgp.inference.mode_leaders import mode_leaders

MODES = 4


def _arrays(rng: np.random.Generator, graphs: int, samples: int, roles: bool) -> dict:
    """Random leaders: kinds -1 / 0 / 1 with few candidate agents, so that ties and leaderless modes occur."""
    arrays = {"mode": rng.integers(0, MODES, (graphs, samples))}
    for prefix in ("", "binding_", "queue_", "walker_") if roles else ("",):
        kind = rng.choice([-1, 0, 1], (graphs, samples), p=[0.4, 0.4, 0.2])
        arrays[prefix + "kind"] = kind
        arrays[prefix + "index"] = np.where(
            kind < 0, -1, rng.integers(0, 3, (graphs, samples)) + 3 * np.arange(graphs)[:, None]
        )
    for name in ("gap", "speed", "acceleration"):
        arrays[name] = rng.normal(size=(graphs, samples)).astype(np.float32)
    return arrays


def _ids(graphs: int) -> tuple[list[dict], dict]:
    ptr = {VEHICLE: np.arange(0, 3 * graphs + 1, 3), PEDESTRIAN: np.arange(0, 3 * graphs + 1, 3)}
    ids = [
        {VEHICLE: [f"v{g}-{i}" for i in range(3)], PEDESTRIAN: [f"p{g}-{i}" for i in range(3)]}
        for g in range(graphs)
    ]
    return ids, ptr


def _name(kind: int, index: int, g: int) -> str:
    return f"{'p' if kind == 1 else 'v'}{g}-{index - 3 * g}"


def _most_frequent(pairs: list[tuple[int, int]]) -> tuple[int, int]:
    counts = Counter(pairs)
    best = max(counts.values())
    return min(p for p, c in counts.items() if c == best)


def _expected(arrays: dict, g: int, k: int) -> tuple | None:
    mine = arrays["mode"][g] == k
    kinds, index = arrays["kind"][g][mine], arrays["index"][g][mine]
    if not mine.any() or (kinds < 0).sum() * 2 >= mine.sum():
        return None
    kind, node = _most_frequent([(int(a), int(b)) for a, b in zip(kinds, index, strict=True) if a >= 0])
    same = (kinds == kind) & (index == node)
    agent = _name(kind, node, g)
    others = []
    for role in ("binding", "queue", "walker"):
        if f"{role}_kind" not in arrays:
            others.append(None)
            continue
        pairs = zip(
            arrays[f"{role}_kind"][g][mine][same], arrays[f"{role}_index"][g][mine][same], strict=True
        )
        other_kind, other_node = _most_frequent([(int(a), int(b)) for a, b in pairs])
        found = _name(other_kind, other_node, g) if other_kind >= 0 else None
        named = (agent,) if role == "walker" else (agent, *others)  # a walker is never the binding agent's
        others.append(None if found in named else found)
    means = [
        float(arrays[n][g][mine][same].astype(np.float64).mean()) for n in ("gap", "speed", "acceleration")
    ]
    return agent, float(same.sum() / mine.sum()), *means, *others


@pytest.mark.parametrize("roles", [False, True])
@pytest.mark.parametrize("seed", range(5))
def test_each_mode_gets_its_most_frequent_leader_as_defined(seed, roles):
    rng = np.random.default_rng(seed)
    graphs = 3
    arrays = _arrays(rng, graphs, samples=int(rng.integers(4, 40)), roles=roles)
    ids, ptr = _ids(graphs)
    got = mode_leaders(arrays, ids, ptr, MODES)
    assert len(got) == graphs
    for g in range(graphs):
        assert len(got[g]) == MODES
        for k in range(MODES):
            want, leader = _expected(arrays, g, k), got[g][k]
            if want is None:
                assert leader is None
                continue
            values = (
                leader.agent,
                leader.share,
                leader.gap_m,
                leader.speed_mps,
                leader.acceleration_mps2,
                leader.binding_agent,
                leader.queue_agent,
                leader.walker_agent,
            )
            assert values[0] == want[0] and values[5:] == want[5:]
            assert values[1:5] == pytest.approx(want[1:5], rel=1e-9, abs=1e-9)


def test_a_mode_without_samples_or_mostly_without_leaders_has_none():
    arrays = {
        "mode": np.array([[0, 0, 0, 1]]),
        "kind": np.array([[0, -1, -1, 1]]),
        "index": np.array([[2, -1, -1, 0]]),
        **{n: np.zeros((1, 4), np.float32) for n in ("gap", "speed", "acceleration")},
    }
    ids, ptr = _ids(1)
    (leaders,) = mode_leaders(arrays, ids, ptr, MODES)
    assert leaders[0] is None  # two of three have nobody in the way
    assert leaders[1].agent == "p0-0" and leaders[1].share == 1.0
    assert leaders[2] is None and leaders[3] is None  # no samples
