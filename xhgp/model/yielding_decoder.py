"""The yielding decoder (`model.decoder: yielding`): the paper's decoder, each trajectory then held back
along itself so that it never gets further than an IDM driver could behind the agent in the way of its path.

For each sample, the paper's latent decoder gives a trajectory; a small MLP of (its path's context and
leader features, its latent z) gives IDM's parameters (`car_following.IDM_RANGES`); a rollout from the focal
car's speed behind the path's leader (`in_the_way.py`, moving at its current speed) gives how far the car can
get at each step, `reach` [S, 12] m. Where the trajectory's own arc length would pass it, the point is moved
back along the trajectory's polyline to `reach`. IDM never reaches the leader's bumper (its gap term), so no
mode drives through the agent in the way, whatever the learned parameters; with nobody in the way `reach` is
infinite and the trajectory is the paper decoder's, bit for bit: the decoder starts from a checkpoint of the
paper's decoder (`decoder.mlp.*`), only `decoder.idm.*` new.
With `leader_motion: predicted` the leaders change speed at an acceleration predicted from their encoding
(`car_following.LeaderMotion`, `decoder.leader_motion.*`, new as well), so the cap behind the head of a
queue that drives off opens instead of holding every mode at its bumper. With `yielding_cap: leader` there is
no IDM head: a mode may get up to its leaders' backs less a margin (`behind_leaders`), so following a car at
the recorded traffic's short headways costs nothing, and still no mode drives through the agent in the way.
With `leader_until_clear`, a pedestrian walking across the path holds it back only until it has walked out of
the path's way (`in_the_way.PathLeaders.clear_s`) and one standing not at all (`walking_until`); with
`leader` a pedestrian in the way holds it back for the whole horizon. With `yielding_resume: accelerate` a
mode once held goes on from the speed it was held at (`held_back`) instead of jumping back onto its own
trajectory when nothing holds it any more. With `leader_waits_for_walkers` a vehicle leader stays behind the
pedestrian walking across the path beyond it until the walker has cleared (`waited_for_walkers`), so the
mode behind waits too. `leader_spread` adds to each sampled
trajectory's leader acceleration a part of its own from its latent (scaled, with `leader_uncertainty`, by a
head's standard deviation for that leader); `Prediction.mode_leaders` reports the head's value per path.
With `decoder_sees_leaders` the trajectory network itself also sees each path's first agent in the way
(`leader_context.LeaderContext`), so that a mode's own speed can depend on whether anyone is ahead.

Why: the paper's decoder slows for a car ahead only as far as its attention context says so; here slowing
for the first agent in the way is structural, and an edit that puts nobody in the way changes nothing. It is
a cap, not a subtracted distance: subtracting what the leader costs against a free-road rollout can be
learned away on recorded traffic (parameters that make the two rollouts equal); a cap below the leader's
bumper cannot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import nn

from xhgp.constants import FRAME_S, FUTURE_FRAMES
from xhgp.model.car_following import (
    IDM_RANGES,
    LEADER_FEATURES,
    LEADER_MAX_ACCELERATION,
    LeaderMotion,
    LeaderUncertainty,
    WalkerAhead,
    followed,
    idm_parameters,
    idm_rollout,
    leader_mlp,
    leader_steps,
    start_at_typical_idm,
)
from xhgp.model.decoder import LatentDecoder
from xhgp.model.in_the_way import PathLeaders
from xhgp.model.leader_attribute import LeaderAttribute
from xhgp.model.leader_context import ControlContext, LeaderContext
from xhgp.model.path_geometry import PathPolylines
from xhgp.model.rowwise import RowLinear, zero_layer

IDM_HIDDEN = 64
LEADER_CAP_MARGIN_M = 1.0  # cap "leader": the least bumper-to-bumper gap a mode keeps to its leader
# Where the IDM head starts: the recorded town's drivers (SUMO's Krauss model, xhgp/synth/agent_types.py:
# headway tau 1 s, minimum gap 2.5 m, acceleration 2.6 m/s^2, braking 3.5 m/s^2 for cars), so that the cap
# starts where recorded traffic follows rather than at IDM's more cautious textbook values.
RECORDED_TRAFFIC_IDM = {
    "time_headway": 1.0,
    "minimum_gap": 2.5,
    "max_acceleration": 2.6,
    "comfortable_deceleration": 3.5,
}


def held_back(
    traj: torch.Tensor, reach: torch.Tensor, resume_acceleration: float | None = None, dt: float = FRAME_S
) -> torch.Tensor:
    """Trajectories [S, T, 2] (m, agent frame, starting from the origin) with each point whose arc length
    along the trajectory passes `reach` [S, T] m (non-decreasing in T; inf: no limit) moved back along the
    trajectory's polyline to that arc length. Points within reach are returned as they are.

    resume_acceleration (m/s^2): None, a point is held only while its reach binds, so a mode whose leader
    leaves (a pedestrian that has crossed) jumps back to its own trajectory in one step; given, a mode once
    held goes on from the speed it was held at, gaining at most this much speed a second and never going
    faster than its own trajectory's step, so the time it waited stays lost (`resumed_arc`)."""
    s, t, _ = traj.shape
    points = torch.cat([traj.new_zeros(s, 1, 2), traj], 1)  # [S, T + 1, 2]
    segment = points[:, 1:] - points[:, :-1]  # [S, T, 2]
    length = torch.sqrt((segment * segment).sum(-1) + 1e-12)  # no infinite gradient for a stopped step
    arc = torch.cat([traj.new_zeros(s, 1), length.cumsum(1)], 1)  # [S, T + 1]
    if resume_acceleration is None:
        beyond = arc[:, 1:] > reach
        target = torch.cummax(torch.minimum(arc[:, 1:], reach.clamp(min=0.0)), 1).values  # [S, T]
    else:
        target = resumed_arc(arc, reach, resume_acceleration, dt)
        beyond = target < arc[:, 1:]
    rows = beyond.any(1).nonzero().squeeze(1)  # held at some step: the others stay as they are
    arc, target, length, points, segment = (x[rows] for x in (arc, target, length, points, segment))
    index = torch.searchsorted(arc.detach().contiguous(), target.detach().contiguous(), right=True) - 1
    index = index.clamp(0, t - 1)
    start = arc.gather(1, index)
    frac = ((target - start) / length.gather(1, index)).clamp(0.0, 1.0).unsqueeze(-1)
    at = index.unsqueeze(-1).expand(-1, -1, 2)
    moved = points.gather(1, at) + frac * segment.gather(1, at)
    return traj.index_put((rows,), torch.where(beyond[rows].unsqueeze(-1), moved, traj[rows]))


def resumed_arc(arc: torch.Tensor, reach: torch.Tensor, acceleration: float, dt: float) -> torch.Tensor:
    """[S, T] m: the arc length reached at each step by a mode whose own trajectory has arc lengths
    arc [S, T + 1] (from 0) and that may not pass reach [S, T]: until it is first held it follows its own
    steps; once held, each step is at most its own step and at most the last step's speed plus
    `acceleration` x dt, and never backwards."""
    own = arc[:, 1:] - arc[:, :-1]  # [S, T] its own step lengths
    limit = reach.clamp(min=0.0)
    done = arc.new_zeros(arc.shape[0])
    speed = own[:, 0] / dt
    held = torch.zeros_like(done, dtype=torch.bool)
    out = []
    for k in range(own.shape[1]):
        # not held yet: its own arc itself (done + own step would round away from it by an ulp)
        step = torch.minimum(own[:, k], (speed + acceleration * dt) * dt)
        goes = torch.where(held, done + step, arc[:, k + 1])
        reached = torch.maximum(torch.minimum(goes, limit[:, k]), done)
        held = held | (reached < arc[:, k + 1])
        speed, done = (reached - done) / dt, reached
        out.append(reached)
    return torch.stack(out, 1)


@dataclass(frozen=True)
class WalkersBeyond:
    """The nearest pedestrian walking across the path beyond each of a follower's leaders [S, L]: room (m,
    how far the leader may go before it; inf: none, or the leader is a pedestrian) and clear_s (s, when it
    will have left the way)."""

    room: torch.Tensor
    clear_s: torch.Tensor


def waited_for_walkers(
    distances: list[torch.Tensor], walkers: WalkersBeyond, dt: float = FRAME_S
) -> list[torch.Tensor]:
    """How far leaders have got by each step ([steps] of [S, L] m) when each moves by its own steps
    `distances` ([steps] of [S, L] m, `leader_steps`) but stays within `walkers.room` while its walker is in
    the way: a step it could not take whole it takes again once the walker has cleared, so a car that waited
    drives off from where it stood as it would have from the start. Where no walker holds a leader, its own
    steps summed, bit for bit."""
    own = torch.stack(distances, -1)  # [S, L, steps]
    taken = torch.zeros_like(walkers.room, dtype=torch.long)  # [S, L] how many of its own steps it has made
    travelled, out = torch.zeros_like(walkers.room), []
    for k in range(len(distances)):
        wants = travelled + own.gather(-1, taken.unsqueeze(-1)).squeeze(-1)
        waiting = walkers.clear_s > (k + 1) * dt
        limit = torch.where(waiting, torch.maximum(walkers.room.clamp(min=0.0), travelled), math.inf)
        reached = torch.minimum(wants, limit)
        taken = taken + (reached >= wants).long()
        travelled = reached
        out.append(travelled)
    return out


def behind_leaders(
    gap: torch.Tensor,
    speed: torch.Tensor,
    acceleration: torch.Tensor | None,
    margin_m: float = LEADER_CAP_MARGIN_M,
    steps: int = FUTURE_FRAMES,
    dt: float = FRAME_S,
    clear_s: torch.Tensor | None = None,
    walkers: WalkersBeyond | None = None,
) -> torch.Tensor:
    """[S, steps] m: how far a follower may travel by each step and stay `margin_m` behind the nearest of its
    leaders' backs: gap [S, L] m bumper to bumper (inf: no leader), each leader at speed [S, L] m/s,
    changing it at acceleration [S, L] m/s^2 (None: it keeps it) as the IDM rollout moves them
    (`leader_steps`), and holding the follower back only until clear_s [S, L] s (a pedestrian that has
    walked across; None: the whole horizon); with `walkers`, each leader waits for the walker beyond it
    (`waited_for_walkers`). Inf where no leader holds it."""
    has = torch.isfinite(gap)
    _, distances = leader_steps(speed, acceleration, has, steps, dt)
    if walkers is None:
        travelled, progress = torch.zeros_like(gap), []
        for distance in distances:
            travelled = travelled + distance
            progress.append(travelled)
    else:
        progress = waited_for_walkers(distances, walkers, dt)
    out = []
    for k, travelled in enumerate(progress):
        holds = has if clear_s is None else has & (clear_s > (k + 1) * dt)
        room = torch.where(holds, gap + travelled - margin_m, torch.full_like(gap, math.inf))
        out.append(room.amin(1).clamp(min=0.0))
    return torch.stack(out, 1)


def walking_until(leaders: PathLeaders) -> torch.Tensor:
    """[U] s: how long each path's leader holds a mode back with cap "leader_until_clear": a vehicle the
    whole horizon (inf), a pedestrian walking across until it has walked out of the way, a pedestrian
    standing not at all (0): in the town's recorded traffic cars drive past pedestrians standing on a
    crossing (docs/experiments/2026-12-24-yielding-with-leader-motion.md)."""
    standing = leaders.is_pedestrian & torch.isinf(leaders.clear_s)
    return torch.where(standing, torch.zeros_like(leaders.clear_s), leaders.clear_s)


@dataclass(frozen=True)
class HoldRule:
    """How the yielding decoder holds a mode back. cap: "idm" (as far as an IDM driver gets), "leader" or
    "leader_until_clear" (up to the leaders' backs, `behind_leaders`); resume_acceleration: None, a mode goes
    back onto its own trajectory as soon as nothing holds it, else it goes on from the speed it was held at
    (`held_back`), m/s^2."""

    cap: str = "idm"
    resume_acceleration: float | None = None
    waits_for_walkers: bool = False


@dataclass(frozen=True)
class LeaderHeads:
    """The yielding decoder's heads for its leaders' motion. agent_encoding: the size of an agent's encoding,
    to predict the leaders' motion from (None: the leaders keep their speed); spread: each sample's leaders
    change speed by the head's prediction plus a part of its own from its latent (`spread`, starting at
    nought); uncertainty: that part scaled by a head's standard deviation per leader (`LeaderUncertainty`)
    instead of LEADER_MAX_ACCELERATION; walker_ahead: the leaders' motion also from the walker beyond each
    (`WalkerAhead`); in_trajectory: the trajectory network also sees each path's first agent in the way
    (`LeaderContext`); controls_in_trajectory: and its first stop line or traffic light (`ControlContext`);
    attribute: the leaders' motion also from their nuScenes attribute (`LeaderAttribute`)."""

    agent_encoding: int | None = None
    spread: bool = False
    uncertainty: bool = False
    walker_ahead: bool = False
    in_trajectory: bool = False
    controls_in_trajectory: bool = False
    attribute: bool = False


class YieldingDecoder(LatentDecoder):
    """The paper's decoder (its `mlp`), held back behind the agent in the way of each path: as far as an IDM
    driver gets (`idm`, cap "idm"), or up to the leader's back less a margin (caps "leader",
    "leader_until_clear")."""

    def __init__(
        self,
        context: int,
        latent: int,
        hidden: int = 128,
        horizon: int = FUTURE_FRAMES,
        hold: HoldRule = HoldRule(),
        leaders: LeaderHeads = LeaderHeads(),
    ) -> None:
        """hold: how a mode is held back (`HoldRule`); leaders: the heads for the leaders' motion."""
        super().__init__(context, latent, hidden, horizon)
        encoding = leaders.agent_encoding
        self.leader_motion = None if encoding is None else LeaderMotion(encoding)
        self.walker_ahead = WalkerAhead() if leaders.walker_ahead else None
        self.leader_attribute = LeaderAttribute() if leaders.attribute else None
        self.leader_context = LeaderContext(hidden) if leaders.in_trajectory else None
        self.control_context = ControlContext(hidden) if leaders.controls_in_trajectory else None
        self.leader_spread = zero_layer(latent, 1) if leaders.spread else None
        self.leader_uncertainty = (
            LeaderUncertainty(encoding) if leaders.uncertainty and encoding is not None else None
        )
        self.cap = hold.cap
        self.resume_acceleration = hold.resume_acceleration
        self.waits_for_walkers = hold.waits_for_walkers
        self.idm = None
        if hold.cap == "idm":  # "leader", "leader_until_clear": no IDM head
            self.idm = nn.Sequential(
                RowLinear(context + LEADER_FEATURES + latent, IDM_HIDDEN),
                nn.LeakyReLU(),
                RowLinear(IDM_HIDDEN, len(IDM_RANGES)),
            )
            start_at_typical_idm(self.idm[2], RECORDED_TRAFFIC_IDM)

    def forward(
        self,
        context: torch.Tensor,
        path: torch.Tensor,
        z: torch.Tensor,
        polylines: PathPolylines,
        leaders: PathLeaders,
        focal_speed: torch.Tensor,
    ) -> torch.Tensor:
        """context: [U, C] one row per distinct path; path: [S] long, each sample's path row; z: [S, latent];
        polylines and leaders of the U paths (with their predicted accelerations when the decoder has a
        leader-motion head); focal_speed [U] m/s. Returns trajectories [S, 12, 2] (agent
        frame, metres)."""
        offset = None if self.leader_context is None else self.leader_context(leaders, focal_speed, polylines)
        if self.control_context is not None:
            offset = offset + self.control_context(polylines)
        traj = super().forward(context, path, z, offset)
        reach = self.reach(context, path, z, polylines, leaders, focal_speed)
        return held_back(traj, reach, self.resume_acceleration)

    def spread(
        self, acceleration: torch.Tensor, z: torch.Tensor, std: torch.Tensor | None = None
    ) -> torch.Tensor:
        """[S, L] m/s^2: each sample's leaders' accelerations [S, L] (the head's, per path) plus the sample's own
        part from its latent z [S, latent] - scaled by std [S, L] m/s^2 when given, else by
        LEADER_MAX_ACCELERATION - within +-LEADER_MAX_ACCELERATION."""
        scale = LEADER_MAX_ACCELERATION if std is None else std
        own = self.leader_spread(z.to(acceleration)) * scale
        return (acceleration + own).clamp(-LEADER_MAX_ACCELERATION, LEADER_MAX_ACCELERATION)

    def reach(
        self,
        context: torch.Tensor,
        path: torch.Tensor,
        z: torch.Tensor,
        polylines: PathPolylines,
        leaders: PathLeaders,
        focal_speed: torch.Tensor,
    ) -> torch.Tensor:
        """[S, 12] m: how far an IDM driver gets behind the path's leader (inf where there is none), or with
        cap "leader" how far the path's leaders' backs less the margin are, the leader keeping its speed or
        changing it at its predicted acceleration."""
        if self.idm is None:
            # without a spread every sample of a path has the same leaders: one row per path, then per sample
            per_path = self.leader_spread is None
            rows = torch.arange(leaders.gap.shape[0], device=path.device) if per_path else path
            gap, leader_speed, acceleration = followed(leaders, rows)
            if self.leader_spread is not None and acceleration is not None:
                std = None
                if leaders.acceleration_std is not None:
                    std = torch.stack([c.acceleration_std[path] for c in leaders.each()], 1)
                acceleration = self.spread(acceleration, z, std)
            clear = None
            if self.cap == "leader_until_clear" and leaders.clear_s is not None:
                clear = torch.stack([walking_until(c)[rows] for c in leaders.each()], 1)
            walkers = None
            if self.waits_for_walkers and leaders.walker_gap is not None:
                room = torch.where(leaders.stacked("is_pedestrian"), math.inf, leaders.stacked("walker_gap"))
                walkers = WalkersBeyond(room[rows], leaders.stacked("walker_clear_s")[rows])
            room = behind_leaders(
                gap, leader_speed, acceleration, steps=self.horizon, clear_s=clear, walkers=walkers
            )
            return room[path] if per_path else room
        raw = leader_mlp(self.idm, context, path, z, leaders, polylines, focal_speed, exact=not self.training)
        params = idm_parameters(raw)
        gap, leader_speed, acceleration = followed(leaders, path)
        behind, _ = idm_rollout(
            focal_speed[path], gap, leader_speed, params, self.horizon, leader_acceleration=acceleration
        )
        return torch.where(
            torch.isfinite(gap).any(1, keepdim=True), behind, torch.full_like(behind, math.inf)
        )
