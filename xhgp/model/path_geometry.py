"""The polyline of each sampled traversal, from the lane nodes' poses, resampled at a fixed arc-length step.

A path is the sequence of its lane nodes' poses (up to 20 a node, about 1 m apart), joined in order. It is
resampled every `SPACING_M` metres of arc length and continued straight past its last pose, so that a rollout
can look up a point at any arc length, differentiably in that arc length. Every operation acts on one path's
row alone: a path's polyline does not depend on the other paths or graphs of the batch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from xhgp.data.scene import LANE_FLAGS

SPACING_M = 1.0
CROSSING_FLAG = 3 + LANE_FLAGS.index("ped_crossing")  # the flag's column in a lane pose's features
CONTROL_FLAGS = [3 + LANE_FLAGS.index(f) for f in ("stop_line", "turn_stop", "traffic_light")]  # a pose where
# traffic may have to stop: a stop or yield line, a turn's stop area, a traffic light's stop area


@dataclass(frozen=True)
class PathPolylines:
    """Every distinct path of a batch, resampled. points [U, L, 2] metres, agent frame, at arc lengths
    0, SPACING_M, ...; tangent [U, L, 2] unit, of the segment starting at each point; length [U] metres of
    real poses (past it the polyline goes straight on); start [U] the arc length of the focal agent's
    projection (the agent frame's origin); offset [U] its signed lateral distance (m, positive to the left);
    step_arc [U, T] the arc length (m) of each step's first pose (past the path's last node: its length);
    control_gap [U] m: along the path from that projection to its first pose on a stop line or at a
    traffic light (inf: none on the path; None: not asked for)."""

    points: torch.Tensor
    tangent: torch.Tensor
    length: torch.Tensor
    start: torch.Tensor
    offset: torch.Tensor
    step_arc: torch.Tensor
    control_gap: torch.Tensor | None = None

    def at(self, path: torch.Tensor, arc: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(points [R, T, 2], unit tangents [R, T, 2]) at arc lengths `arc` [R, T] (m) on rows `path` [R] of
        the paths. Linear between samples, straight on past either end; differentiable in `arc`."""
        steps = self.points.shape[1]
        f = arc / SPACING_M
        index = f.detach().floor().clamp(0, steps - 2).long()
        frac = (f - index).unsqueeze(-1)
        row = path.unsqueeze(1).expand_as(index)
        p0 = self.points[row, index]
        p1 = self.points[row, index + 1]
        return p0 + frac * (p1 - p0), self.tangent[row, index]


def path_polylines(
    lane_poses: torch.Tensor,
    lane_mask: torch.Tensor,
    sequences: torch.Tensor,
    max_length_m: float,
    lane_control: torch.Tensor | None = None,
) -> PathPolylines:
    """The polylines of `sequences` [U, T] (lane node per step, -1 = none) over the lane nodes' poses
    `lane_poses` [N, P, 2] (m, agent frame) with `lane_mask` [N, P] (True = a real pose). Resampled up to
    `max_length_m` of arc length (a fixed number of samples, so it does not depend on the batch). With
    `lane_control` [N, P] bool (a pose on a stop line or at a traffic light), each path's `control_gap`."""
    u, t = sequences.shape
    p = lane_poses.shape[1]
    node = sequences.clamp(min=0)
    raw = lane_poses[node].reshape(u, t * p, 2)
    valid = (lane_mask[node] & (sequences >= 0).unsqueeze(-1)).reshape(u, t * p)
    order = torch.argsort((~valid).to(torch.int8), dim=1, stable=True)  # real poses first, in path order
    raw = raw.gather(1, order.unsqueeze(-1).expand(-1, -1, 2))
    count = valid.sum(1)
    seg = raw[:, 1:] - raw[:, :-1]
    seg_len = seg.norm(dim=-1) * (torch.arange(1, t * p, device=raw.device) < count.unsqueeze(1))
    cum = torch.cat([seg_len.new_zeros(u, 1), seg_len.cumsum(1)], 1)  # [U, T*P]
    length = cum.gather(1, (count - 1).clamp(min=0).unsqueeze(1)).squeeze(1)

    samples = int(max_length_m / SPACING_M) + 2
    grid = torch.arange(samples, dtype=raw.dtype, device=raw.device) * SPACING_M
    grid = grid.expand(u, -1).contiguous()
    last_segment = (count - 2).clamp(min=0).unsqueeze(1)
    index = (torch.searchsorted(cum, grid, right=True) - 1).clamp(min=0)
    index = torch.minimum(index, last_segment)  # past the end: the last segment, extrapolated
    a = raw.gather(1, index.unsqueeze(-1).expand(-1, -1, 2))
    b = raw.gather(1, (index + 1).unsqueeze(-1).expand(-1, -1, 2))
    span = (b - a).norm(dim=-1, keepdim=True)
    direction = torch.where(span > 1e-6, (b - a) / span.clamp(min=1e-6), _forward(raw))
    from_a = (grid - cum.gather(1, index)).unsqueeze(-1)
    points = a + from_a * direction
    straight = count < 2  # one pose (or none): straight on along the focal heading from it
    if straight.any():
        first = raw[:, :1]
        line = first + grid.unsqueeze(-1) * _forward(raw)
        points = torch.where(straight[:, None, None], line, points)
        direction = torch.where(straight[:, None, None], _forward(raw).expand_as(direction), direction)
    start, offset = _projection_of_origin(points, direction)
    per_step = (lane_mask[node].sum(-1) * (sequences >= 0)).long()  # [U, T] real poses of each step
    first_pose = (per_step.cumsum(1) - per_step).clamp(max=t * p - 1)
    step_arc = cum.gather(1, first_pose)
    control_gap = None
    if lane_control is not None:
        flagged = (lane_control[node].reshape(u, t * p) & valid).gather(1, order)  # in `cum`'s order
        ahead = flagged & (cum >= start.unsqueeze(1))
        control_gap = torch.where(ahead, cum, torch.full_like(cum, math.inf)).amin(1) - start
    return PathPolylines(points, direction, length, start, offset, step_arc, control_gap)


def _forward(like: torch.Tensor) -> torch.Tensor:
    """The unit vector along the focal heading (+y), [1, 1, 2]."""
    return like.new_tensor([0.0, 1.0]).view(1, 1, 2)


def _projection_of_origin(points: torch.Tensor, tangent: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(arc length [U], signed lateral offset [U], positive left) of the origin's projection on each path."""
    nearest = points.norm(dim=-1).argmin(1)
    p = points.gather(1, nearest.view(-1, 1, 1).expand(-1, 1, 2)).squeeze(1)
    d = tangent.gather(1, nearest.view(-1, 1, 1).expand(-1, 1, 2)).squeeze(1)
    along = (-p * d).sum(-1).clamp(-SPACING_M, SPACING_M)
    start = nearest.to(points.dtype) * SPACING_M + along
    lateral = (-p * lateral_normal(d)).sum(-1)
    return start, lateral


def lateral_normal(tangent: torch.Tensor) -> torch.Tensor:
    """The unit normal to the left of `tangent` [..., 2] in the agent frame (+x right, +y forward)."""
    return torch.stack([-tangent[..., 1], tangent[..., 0]], -1)
