"""The diff: a pure function of two predictions and their Scenes.

`summarize` reads what the runner reports off one prediction; `diff` compares a counterfactual summary
with the factual one: modes matched by the Hungarian assignment on ADE (scipy's `linear_sum_assignment`),
speeds, manoeuvres, accuracy, route and lane-visit distributions, and the clearance of the modes to every
inserted or moved agent.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import linear_sum_assignment

from runner.results import AgentClearance, Diff, ModePair, PredictionSummary
from xhgp.data.scene import Scene
from xhgp.inference import Prediction
from xhgp.metrics.accuracy import ACCURACY_METRICS, AccuracyScorer
from xhgp.metrics.prediction_measures import (
    MANOEUVRES,
    clearance,
    find_agent,
    focal_attention,
    manoeuvre_shares,
    manoeuvres,
    mean_speed,
    mode_speeds,
    start_policy,
    total_variation,
    traversal_distributions,
)

LANE_CHANGES_SHOWN = 10
SLOWER_MARGIN_MPS = 0.5  # a counterfactual mode is "slower" than its factual match by at least this much


def summarize(scene: Scene, prediction: Prediction, accuracy: dict[str, float]) -> PredictionSummary:
    """The runner's view of one prediction (accuracy from `AccuracyScorer.score`)."""
    modes, probs = prediction.modes.astype(np.float64), prediction.probabilities.astype(np.float64)
    return PredictionSummary(
        modes=modes,
        probabilities=probs,
        mode_speeds=mode_speeds(modes),
        mean_speed=mean_speed(modes, probs),
        manoeuvres=manoeuvre_shares(modes, probs),
        mode_manoeuvres=tuple(manoeuvres(modes)),
        accuracy=dict(accuracy),
        traversals=traversal_distributions(prediction),
        start_policy=start_policy(prediction),
        attention=focal_attention(prediction, scene.focal.instance_token),
        bc_loss=float(prediction.bc_loss),
        filled_lanes=tuple(n.poses[:, :2] for n in prediction.filled_lanes),
    )


def scored(scene: Scene, prediction: Prediction, scorer: AccuracyScorer) -> PredictionSummary:
    """`summarize` with the devkit's metrics of the prediction against the scene's recorded future: how
    every caller scores a factual or a counterfactual prediction."""
    return summarize(scene, prediction, scorer.score(scene, prediction))


def match_modes(factual: PredictionSummary, counterfactual: PredictionSummary) -> tuple[ModePair, ...]:
    """Each factual mode paired with one counterfactual mode, minimising the summed ADE; in factual order."""
    f, c = factual.modes, counterfactual.modes
    cost = np.linalg.norm(f[:, None] - c[None], axis=-1).mean(-1)  # [K, K] ADE
    rows, cols = linear_sum_assignment(cost)
    return tuple(
        ModePair(
            int(i),
            int(j),
            float(cost[i, j]),
            float(np.linalg.norm(f[i, -1] - c[j, -1])),
            float(factual.probabilities[i]),
            float(counterfactual.probabilities[j]),
        )
        for i, j in zip(rows, cols, strict=True)
    )


def identical(a: Prediction, b: Prediction) -> bool:
    """Every number of the two predictions equal: modes, probabilities, traversals, policy, BC loss."""
    return (
        np.array_equal(a.modes, b.modes)
        and np.array_equal(a.probabilities, b.probabilities)
        and a.traversals == b.traversals
        and a.edge_probabilities == b.edge_probabilities
        and a.goal_probabilities == b.goal_probabilities
        and (
            a.bc_loss == b.bc_loss or (math.isnan(a.bc_loss) and math.isnan(b.bc_loss))
        )  # NaN: no traversals
    )


def diff(
    factual: PredictionSummary,
    counterfactual: PredictionSummary,
    same: bool,
    clearances: tuple[AgentClearance, ...] = (),
) -> Diff:
    """Counterfactual against factual; `same` is `identical(...)` of the two predictions."""
    pairs = match_modes(factual, counterfactual)
    slower = np.zeros(factual.mode_speeds.shape[1], dtype=np.int64)
    for pair in pairs:
        slower += (
            counterfactual.mode_speeds[pair.counterfactual]
            < factual.mode_speeds[pair.factual] - SLOWER_MARGIN_MPS
        )
    ft, ct = factual.traversals, counterfactual.traversals
    lanes = set(ft.lane_visits) | set(ct.lane_visits)
    changes = sorted(
        ((t, ft.lane_visits.get(t, 0.0), ct.lane_visits.get(t, 0.0)) for t in lanes),
        key=lambda x: (-abs(x[2] - x[1]), x[0]),
    )
    return Diff(
        pairs=pairs,
        mass_moved=0.5 * sum(abs(p.probability_change) for p in pairs),
        mean_speed_change=counterfactual.mean_speed - factual.mean_speed,
        slower_modes=slower,
        manoeuvre_change={m: counterfactual.manoeuvres[m] - factual.manoeuvres[m] for m in MANOEUVRES},
        accuracy_change={m: counterfactual.accuracy[m] - factual.accuracy[m] for m in ACCURACY_METRICS},
        route_tv=total_variation(ft.routes, ct.routes),
        end_lane_tv=total_variation(ft.end_lanes, ct.end_lanes),
        lane_changes=tuple(c for c in changes[:LANE_CHANGES_SHOWN] if c[1] != c[2]),
        identical=same,
        clearance=clearances,
    )


def agent_clearances(
    edited_agents: dict[str, str],
    counterfactual_scene: Scene,
    factual: PredictionSummary,
    counterfactual: PredictionSummary,
) -> tuple[AgentClearance, ...]:
    """Clearance of the factual and counterfactual modes to every inserted or moved agent (as edited)."""
    out = []
    for agent_id, kind in sorted(edited_agents.items()):
        agent = find_agent(counterfactual_scene, agent_id)
        if agent is None or agent is counterfactual_scene.focal:
            continue
        out.append(
            AgentClearance(
                agent_id, kind, clearance(factual.modes, agent), clearance(counterfactual.modes, agent)
            )
        )
    return tuple(out)


def noise_spread(diffs: list[Diff]) -> dict[str, object]:
    """The largest absolute value of every diff scalar over the noise-seed diffs (per step where per step)."""
    if not diffs:
        return {}

    def worst(values: list[float]) -> float:
        return float(max(abs(v) for v in values))

    return {
        "mass_moved": worst(d.mass_moved for d in diffs),
        "mode_ade": worst(p.ade for d in diffs for p in d.pairs if p.p_factual > 0 or p.p_counterfactual > 0),
        "mean_speed_change": np.max(np.abs([d.mean_speed_change for d in diffs]), axis=0),
        "slower_modes": np.max([d.slower_modes for d in diffs], axis=0),
        "manoeuvre_change": {m: worst(d.manoeuvre_change[m] for d in diffs) for m in MANOEUVRES},
        "accuracy_change": {m: worst(d.accuracy_change[m] for d in diffs) for m in ACCURACY_METRICS},
        "route_tv": worst(d.route_tv for d in diffs),
        "end_lane_tv": worst(d.end_lane_tv for d in diffs),
    }
