"""The paired counterfactual loss: a factual sample and its re-simulated counterfactual side by side, and the
predicted change of expected speed held to the simulated one.

Faithfulness measures how a prediction changes when the world is edited; nothing in min-ADE looks at that
difference. Here each pair's expected speed at 2, 4 and 6 s - the mean over the sampled trajectories, which
with `probabilities: fraction` is the probability-weighted speed of the modes before clustering; with a stop
head, the mean under its sample weights (`stop_calibration.stop_weights`), which give the modes their
probabilities - is taken on both sides, and the Huber loss compares (counterfactual - factual) with
(simulated - recorded).
"""

from __future__ import annotations

import torch

from xhgp.constants import FRAME_S

CHANGE_STEPS = (3, 7, 11)  # future step indices at 2 s, 4 s, 6 s
HUBER_DELTA_MPS = 1.0


def trajectory_speeds(trajectories: torch.Tensor) -> torch.Tensor:
    """[..., 12] m/s over each 0.5 s step of trajectories [..., 12, 2] (metres, from (0, 0) at t = 0)."""
    start = torch.zeros_like(trajectories[..., :1, :])
    return torch.diff(torch.cat([start, trajectories], -2), dim=-2).norm(dim=-1) / FRAME_S


def paired_change_loss(
    trajectories: torch.Tensor,
    futures: torch.Tensor,
    pairs: int,
    steps: tuple[int, ...] = CHANGE_STEPS,
    weights: torch.Tensor | None = None,
    delta: float = HUBER_DELTA_MPS,
) -> torch.Tensor:
    """The mean Huber loss (m/s) between predicted and true changes of expected speed at `steps`.

    trajectories [2P, S, 12, 2]: every sampled trajectory of P factual graphs, then of their P
    counterfactuals in the same order; futures [2P, 12, 2]: their labels (recorded, then simulated);
    weights [2P, S] (optional, >= 0): each sample's weight in its graph's expected speed (default equal);
    delta: where the loss turns from squared to absolute (m/s); it is the Huber loss divided by delta, so at
    the default 1 m/s the plain Huber loss."""
    if trajectories.shape[0] != 2 * pairs or futures.shape[0] != 2 * pairs:
        raise ValueError(
            f"{trajectories.shape[0]} graphs for {pairs} pairs: expected factuals then counterfactuals"
        )
    index = list(steps)
    speeds = trajectory_speeds(trajectories)[..., index]  # [2P, S, len(steps)]
    if weights is None:
        expected = speeds.mean(1)
    else:
        w = weights.to(speeds).unsqueeze(-1)
        expected = (w * speeds).sum(1) / w.sum(1).clamp_min(1e-12)
    true = trajectory_speeds(futures)[:, index]
    predicted_change = expected[pairs:] - expected[:pairs]
    true_change = true[pairs:] - true[:pairs]
    # the Huber loss over its threshold (smooth L1): a miss beyond `delta` pulls with gradient 1 whatever delta
    return torch.nn.functional.smooth_l1_loss(predicted_change, true_change, beta=delta)
