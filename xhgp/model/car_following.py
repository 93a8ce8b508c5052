"""The car-following decoder: each sampled trajectory drives along its path by the Intelligent Driver Model.

Why IDM (Treiber, Hennecke, Helbing 2000): it is a published car-following model calibrated on real
traffic, its five parameters mean something a researcher can read (desired speed, time headway, maximum
acceleration, comfortable deceleration, minimum gap), it is collision-free for sane parameters, and it is
smooth, so it trains by back-propagation. It is not SUMO's Krauss model, which made the town's ground
truth: the prior is one a model trained on real traffic could use.

For each sample, an MLP of (its path's context and leader features, its latent z) gives the IDM parameters
and a bounded residual, longitudinal (+-`residual_along_m` along the path, 3 m unless the config says; or,
with `longitudinal: acceleration`, an acceleration added to IDM's at each step) and lateral
(+-`residual_across_m`, 2 m, plus the focal agent's offset from the path decaying at a predicted rate), so a
mode can still stop at a stop line or a light, or change lane. The rollout runs 12 steps of 0.5 s, the leader (the
first agent in the way, `in_the_way.py`) moving at its current speed along the path.
"""

from __future__ import annotations

import math
from dataclasses import replace

import torch
from torch import nn

from xhgp.constants import FRAME_S, FUTURE_FRAMES
from xhgp.model.gather import rows_at
from xhgp.model.in_the_way import PathLeaders
from xhgp.model.path_geometry import PathPolylines, lateral_normal
from xhgp.model.rowwise import RowLinear, fourth_power, linear, sigmoid, softplus, zero_layer

MAX_DECELERATION = 9.0  # m/s^2, an emergency stop
MAX_ACCELERATION = 5.0  # m/s^2, the most a residual can add up to
MIN_GAP_M = 0.25  # the gap IDM's interaction term divides by is never below this
NO_LEADER_GAP_M = 1e4
LEADER_MAX_SPEED = 20.0  # m/s, a predicted leader's speed is held within [0, this]
LEADER_MAX_ACCELERATION = 3.0  # m/s^2, the predicted leader's |acceleration| at most
MIN_LEADER_STD_MPS2 = 0.05  # the least uncertainty of a leader's acceleration (`LeaderUncertainty`)
LEADER_MOTION_FEATURES = 4  # gap, speed, is a pedestrian, focal speed
LEADER_FEATURES = 6  # has a leader, gap, leader speed, leader is a pedestrian, focal speed, lateral offset

# IDM parameters: (lowest, highest, initial value) of each; a sigmoid maps the MLP's output onto the range
IDM_RANGES = {
    "desired_speed": (0.5, 30.0, 14.0),  # m/s
    "time_headway": (0.5, 3.0, 1.2),  # s
    "max_acceleration": (0.3, 4.0, 1.5),  # m/s^2
    "comfortable_deceleration": (0.5, 5.0, 2.5),  # m/s^2
    "minimum_gap": (0.5, 5.0, 2.0),  # m
}
INITIAL_MERGE_RATE = 0.5  # 1/s: how fast the focal agent's offset from its path decays, at initialisation


def leader_features(leaders: PathLeaders, focal_speed: torch.Tensor, offset: torch.Tensor) -> torch.Tensor:
    """[U, LEADER_FEATURES] per path, scaled to about unit range: focal_speed [U] m/s and offset [U] m are
    the path's graph's focal speed and the focal agent's lateral offset from the path."""
    has = torch.isfinite(leaders.gap)
    gap = torch.where(has, leaders.gap.clamp(0.0, 100.0), torch.full_like(leaders.gap, 100.0))
    return torch.stack(
        [
            has.to(gap.dtype),
            gap / 50.0,
            leaders.speed / 10.0,
            leaders.is_pedestrian.to(gap.dtype),
            focal_speed / 10.0,
            offset.clamp(-10.0, 10.0) / 3.5,
        ],
        -1,
    )


def idm_parameters(raw: torch.Tensor) -> dict[str, torch.Tensor]:
    """IDM's parameters {name: [S]} in their units from an MLP's raw outputs [S, >= len(IDM_RANGES)] (the
    first columns, each mapped by a sigmoid onto its range)."""
    return {
        name: low + (high - low) * sigmoid(raw[:, i])
        for i, (name, (low, high, _)) in enumerate(IDM_RANGES.items())
    }


def start_at_typical_idm(layer: nn.Linear, initial: dict[str, float] | None = None) -> None:
    """A last layer whose outputs start near IDM's typical values (`IDM_RANGES`' third column), or near
    `initial`'s values for the parameters it names."""
    initial = initial or {}
    with torch.no_grad():
        layer.weight.mul_(0.1)
        for i, (name, (low, high, typical)) in enumerate(IDM_RANGES.items()):
            x = (initial.get(name, typical) - low) / (high - low)
            layer.bias[i] = math.log(x / (1 - x))


def leader_mlp(
    mlp: nn.Sequential,
    context: torch.Tensor,
    path: torch.Tensor,
    z: torch.Tensor,
    leaders: PathLeaders,
    polylines: PathPolylines,
    focal_speed: torch.Tensor,
    exact: bool,
) -> torch.Tensor:
    """A (RowLinear, activation, RowLinear) MLP over (each path's context and leader features, each sample's
    latent) [S, outputs]: the first layer's product split by input, the per-path part once per path."""
    first, activation, last = mlp
    per_path_input = torch.cat(
        [context, leader_features(leaders, focal_speed, polylines.offset).to(context)], -1
    )
    c = per_path_input.shape[1]
    per_path = linear(per_path_input, first.weight[:, :c], exact=exact)
    per_sample = linear(z.to(context), first.weight[:, c:], first.bias, exact=exact)
    return last(activation(rows_at(per_path, path) + per_sample))


def idm_rollout(
    speed: torch.Tensor,
    gap: torch.Tensor,
    leader_speed: torch.Tensor,
    params: dict[str, torch.Tensor],
    steps: int = FUTURE_FRAMES,
    dt: float = FRAME_S,
    leader_acceleration: torch.Tensor | None = None,
    acceleration_residual: torch.Tensor | None = None,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Distance travelled (m) [R, steps] and speed (m/s) [R, steps] after each step, from speed [R] (m/s),
    the bumper gap to the leader [R] (m, inf: none) moving at leader_speed [R] (m/s), with IDM's parameters
    [R] each. gap and leader_speed may be [R, L], L leaders each: the follower takes the least of the L
    accelerations. The leaders keep their speed, or change it at leader_acceleration [R, L] (m/s^2) within
    [0, LEADER_MAX_SPEED]. Ballistic update; speeds never negative; accelerations within
    [-MAX_DECELERATION, max_acceleration], then `acceleration_residual` [R, steps] (m/s^2) added to each
    step's (the decoder's longitudinal freedom in `longitudinal: acceleration`), within
    [-MAX_DECELERATION, MAX_ACCELERATION]."""
    v0, headway = params["desired_speed"], params["time_headway"]
    a, b, s0 = params["max_acceleration"], params["comfortable_deceleration"], params["minimum_gap"]
    if gap.dim() == 1:
        gap, leader_speed = gap.unsqueeze(1), leader_speed.unsqueeze(1)
    if leader_acceleration is not None and leader_acceleration.dim() == 1:
        leader_acceleration = leader_acceleration.unsqueeze(1)
    has_leader = torch.isfinite(gap)
    g = torch.where(has_leader, gap, torch.full_like(gap, NO_LEADER_GAP_M))
    leader_speeds, leader_distances = leader_steps(leader_speed, leader_acceleration, has_leader, steps, dt)
    root = (2.0 * torch.sqrt(a * b)).unsqueeze(1)
    v, travelled = speed, torch.zeros_like(speed)
    distances, speeds = [], []
    for k in range(steps):
        vl = leader_speeds[k]
        vv = v.unsqueeze(1)
        desired_gap = s0.unsqueeze(1) + (vv * headway.unsqueeze(1) + vv * (vv - vl) / root).clamp(min=0.0)
        interaction = torch.where(
            has_leader, (desired_gap / g.clamp(min=MIN_GAP_M)) ** 2, torch.zeros_like(g)
        ).amax(1)
        acceleration = a * (1.0 - fourth_power(v / v0) - interaction)
        acceleration = torch.maximum(torch.minimum(acceleration, a), torch.full_like(a, -MAX_DECELERATION))
        if acceleration_residual is not None:
            acceleration = (acceleration + acceleration_residual[:, k]).clamp(
                -MAX_DECELERATION, MAX_ACCELERATION
            )
        v_next = (v + acceleration * dt).clamp(min=0.0)
        step = 0.5 * (v + v_next) * dt
        travelled = travelled + step
        g = g + leader_distances[k] - step.unsqueeze(1)
        v = v_next
        distances.append(travelled)
        speeds.append(v)
    return torch.stack(distances, 1), torch.stack(speeds, 1)


def leader_steps(
    speed: torch.Tensor,
    acceleration: torch.Tensor | None,
    has: torch.Tensor,
    steps: int = FUTURE_FRAMES,
    dt: float = FRAME_S,
) -> tuple[list[torch.Tensor], list[torch.Tensor]]:
    """How leaders move over a rollout: each one's speed at the start of each step ([steps] of [R, L] m/s) and
    the distance it covers in that step ([steps] of [R, L] m), from speed [R, L] (0 where `has` is false),
    keeping it (acceleration None) or changing it at acceleration [R, L] m/s^2 within [0, LEADER_MAX_SPEED]."""
    v = torch.where(has, speed, torch.zeros_like(speed))
    speeds, distances = [], []
    for _ in range(steps):
        speeds.append(v)
        if acceleration is None:
            distances.append(v * dt)
        else:
            v_next = clamped_passing_gradient(v + acceleration * dt, 0.0, LEADER_MAX_SPEED)
            distances.append(0.5 * (v + v_next) * dt)
            v = torch.where(has, v_next, v)
    return speeds, distances


def clamped_passing_gradient(x: torch.Tensor, low: float, high: float) -> torch.Tensor:
    """x clamped to [low, high], its gradient passed as if unclamped: a stopped leader whose predicted
    acceleration is negative still tells the leader-motion head which way to move (a plain clamp gives it
    nothing, so a head that starts below nought for a queue's head never learns that it drives off)."""
    return x + (x.clamp(low, high) - x).detach()


class LeaderMotion(nn.Module):
    """Each path's leaders' acceleration over the horizon (m/s^2, within +-LEADER_MAX_ACCELERATION), from the
    leader's encoding after message passing and its gap and speed: a queue's head that will drive off, a car
    that will brake. Starts at nought, the constant-speed leader."""

    def __init__(self, hidden: int, width: int = 32) -> None:
        super().__init__()
        self.mlp = nn.Sequential(
            RowLinear(hidden + LEADER_MOTION_FEATURES, width), nn.LeakyReLU(), RowLinear(width, 1)
        )
        with torch.no_grad():
            self.mlp[2].weight.mul_(0.1)
            self.mlp[2].bias.zero_()

    def forward(
        self,
        encodings: torch.Tensor,
        leaders: PathLeaders,
        focal_speed: torch.Tensor,
        offset: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """[U, L] m/s^2 for the U paths' L leaders (`followed`'s order); encodings [U, L, hidden] (zeros where a
        path has no leader), focal_speed [U] m/s; offset [U, L]: added to the MLP's output before its tanh
        (`WalkerAhead`; None: nothing)."""
        raw, has = self.raw(encodings, leaders, focal_speed)
        if offset is not None:
            raw = raw + offset
        return torch.where(has, LEADER_MAX_ACCELERATION * torch.tanh(raw), torch.zeros_like(raw))

    def raw(
        self, encodings: torch.Tensor, leaders: PathLeaders, focal_speed: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """The MLP's output [U, L] and whether each path has that leader [U, L] (`forward`'s arguments)."""
        gaps, speeds = leaders.stacked("gap"), leaders.stacked("speed")
        pedestrians = leaders.stacked("is_pedestrian")
        has = torch.isfinite(gaps)
        features = torch.stack(
            [
                torch.where(has, gaps.clamp(0.0, 100.0), torch.full_like(gaps, 100.0)) / 50.0,
                speeds / 10.0,
                pedestrians.to(gaps.dtype),
                focal_speed.unsqueeze(1).expand_as(gaps) / 10.0,
            ],
            -1,
        )
        return self.mlp(torch.cat([encodings.to(gaps), features], -1)).squeeze(-1), has


WALKER_FEATURES = 4  # WalkerAhead's inputs per leader


class WalkerAhead(nn.Module):
    """What the nearest pedestrian walking across beyond each leader (`in_the_way.walker_beyond`) changes of
    the leader's predicted acceleration, before `LeaderMotion`'s tanh: a car that must wait for a walker on
    the crossing in front of it brakes, and the queue behind it with it. From whether there is one, the room
    the leader has before it, when it clears the way and the leader's speed; starts at nought (the head as it
    was, bit for bit)."""

    def __init__(self, width: int = 16) -> None:
        super().__init__()
        self.mlp = nn.Sequential(RowLinear(WALKER_FEATURES, width), nn.LeakyReLU(), zero_layer(width, 1))

    def forward(self, leaders: PathLeaders) -> torch.Tensor:
        """[U, L] the offset for the U paths' L leaders (`PathLeaders.each`' order; 0 where a leader has no
        walker beyond it); `leaders` carry `walker_gap` and `walker_clear_s`."""
        gap, clear = leaders.stacked("walker_gap"), leaders.stacked("walker_clear_s")
        speed = leaders.stacked("speed")
        has = torch.isfinite(gap)
        features = torch.stack(
            [
                has.to(gap.dtype),
                torch.where(has, gap.clamp(0.0, 50.0), torch.full_like(gap, 50.0)) / 50.0,
                torch.where(has, clear.clamp(0.0, 6.0), torch.zeros_like(clear)) / 6.0,
                speed / 10.0,
            ],
            -1,
        )
        out = self.mlp(features).squeeze(-1)
        return torch.where(has, out, torch.zeros_like(out))


class LeaderUncertainty(LeaderMotion):
    """How uncertain each path's leaders' acceleration is (m/s^2, a standard deviation >= MIN_LEADER_STD_MPS2),
    from the same inputs as `LeaderMotion`: a queue's head at a light may drive off or stay, a car stopped in
    the lane stays. Starts at 1 m/s^2 for every leader."""

    def __init__(self, hidden: int, width: int = 32) -> None:
        super().__init__(hidden, width)
        with torch.no_grad():
            self.mlp[2].bias.fill_(math.log(math.expm1(1.0 - MIN_LEADER_STD_MPS2)))

    def forward(
        self, encodings: torch.Tensor, leaders: PathLeaders, focal_speed: torch.Tensor
    ) -> torch.Tensor:
        """[U, L] m/s^2 (0 where a path has no such leader); the arguments as `LeaderMotion`'s."""
        raw, has = self.raw(encodings, leaders, focal_speed)
        std = softplus(raw) + MIN_LEADER_STD_MPS2
        return torch.where(has, std, torch.zeros_like(std))


def leader_agents(leaders: PathLeaders) -> torch.Tensor:
    """[U, L] the batch agent index of each path's first (binding, queue's end) leader, -1 where none."""
    return leaders.stacked("agent")


def followed(
    leaders: PathLeaders, path: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor | None]:
    """The gaps [S, L], speeds [S, L] and accelerations [S, L] (None: held at their speed) of the leaders an
    IDM follower on each sample's path (`path` [S]) brakes for: the first agent in the way, the binding one
    and the queue's end when the leaders carry them (`PathLeaders.each`). A gap is the room the leader
    leaves: its bumper gap less its `room_offset`."""
    chosen = leaders.each()
    gap = torch.stack([(c.gap if c.room_offset is None else c.gap - c.room_offset)[path] for c in chosen], 1)
    speed = torch.stack([c.speed[path] for c in chosen], 1)
    if leaders.acceleration is None:
        return gap, speed, None
    return gap, speed, torch.stack([c.acceleration[path] for c in chosen], 1)


def with_motion(
    leaders: PathLeaders, acceleration: torch.Tensor, std: torch.Tensor | None = None
) -> PathLeaders:
    """`leaders` whose first (binding, queue's end) agent changes speed at `acceleration` [U, L] m/s^2 (`each`'s
    order), uncertain by `std` [U, L] m/s^2 when given."""

    def moving(c: PathLeaders, i: int) -> PathLeaders:
        return replace(
            c, acceleration=acceleration[:, i], acceleration_std=None if std is None else std[:, i]
        )

    i = 1
    binding = queue = None
    if leaders.binding is not None:
        binding, i = moving(leaders.binding, i), i + 1
    if leaders.queue is not None:
        queue = moving(leaders.queue, i)
    return replace(moving(leaders, 0), binding=binding, queue=queue)


class CarFollowingDecoder(nn.Module):
    """Trajectories from IDM rollouts along each sample's path, with bounded residuals."""

    def __init__(
        self,
        context: int,
        latent: int,
        hidden: int = 128,
        horizon: int = FUTURE_FRAMES,
        agent_encoding: int | None = None,
        residual_m: tuple[float, float] = (3.0, 2.0),
        acceleration_residual: float | None = None,
        walker_ahead: bool = False,
    ) -> None:
        """agent_encoding: the size of an agent's encoding, to predict the leaders' motion from (None: the
        leaders keep their speed); residual_m: the bounds (along, across the path) of the residuals, metres;
        acceleration_residual: the longitudinal residual is an acceleration added to IDM's at each step,
        within +-this (m/s^2), instead of a distance along the path; walker_ahead: the leaders' motion also
        from the walker beyond each (`WalkerAhead`)."""
        super().__init__()
        self.residual_along_m, self.residual_across_m = residual_m
        self.acceleration_residual = acceleration_residual
        self.latent = latent
        self.horizon = horizon
        self.leader_motion = None if agent_encoding is None else LeaderMotion(agent_encoding)
        self.walker_ahead = WalkerAhead() if walker_ahead else None
        outputs = len(IDM_RANGES) + 1 + 2 * horizon  # IDM, merge rate, residuals along and across
        self.mlp = nn.Sequential(
            RowLinear(context + LEADER_FEATURES + latent, hidden), nn.LeakyReLU(), RowLinear(hidden, outputs)
        )
        with torch.no_grad():
            self.mlp[2].bias.zero_()  # residuals start at nought
        start_at_typical_idm(self.mlp[2])
        with torch.no_grad():
            self.mlp[2].bias[len(IDM_RANGES)] = math.log(math.expm1(INITIAL_MERGE_RATE))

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
        leader-motion head, `with_motion`); focal_speed [U] m/s (the path's graph's focal agent). Returns
        trajectories [S, 12, 2] (agent frame, metres)."""
        raw = self.raw_outputs(context, path, z, leaders, polylines, focal_speed)
        params, merge_rate, along, across = self.split_outputs(raw)
        gap, leader_speed, acceleration = followed(leaders, path)
        own = None
        if self.acceleration_residual is not None:  # the longitudinal freedom acts on speed, not position
            own, along = along, torch.zeros_like(along)
        travelled, _ = idm_rollout(
            focal_speed[path],
            gap,
            leader_speed,
            params,
            self.horizon,
            leader_acceleration=acceleration,
            acceleration_residual=own,
        )
        arc = polylines.start[path].unsqueeze(1) + travelled + along
        point, tangent = polylines.at(path, arc)
        t = torch.arange(1, self.horizon + 1, dtype=raw.dtype, device=raw.device) * FRAME_S
        merge = polylines.offset[path].unsqueeze(1) * torch.exp(-merge_rate.unsqueeze(1) * t)
        return point + (merge + across).unsqueeze(-1) * lateral_normal(tangent)

    def raw_outputs(
        self,
        context: torch.Tensor,
        path: torch.Tensor,
        z: torch.Tensor,
        leaders: PathLeaders,
        polylines: PathPolylines,
        focal_speed: torch.Tensor,
    ) -> torch.Tensor:
        """The MLP's outputs [S, outputs] (`leader_mlp`)."""
        return leader_mlp(
            self.mlp, context, path, z, leaders, polylines, focal_speed, exact=not self.training
        )

    def split_outputs(
        self, raw: torch.Tensor
    ) -> tuple[dict[str, torch.Tensor], torch.Tensor, torch.Tensor, torch.Tensor]:
        """(IDM parameters {name: [S]} in their units, merge rate [S] 1/s, longitudinal residual [S, 12] m, or
        m/s^2 with `acceleration_residual`, lateral residual [S, 12] m) of the MLP's outputs [S, outputs]."""
        n = len(IDM_RANGES)
        params = idm_parameters(raw)
        merge_rate = softplus(raw[:, n])
        bound = self.residual_along_m if self.acceleration_residual is None else self.acceleration_residual
        along = bound * torch.tanh(raw[:, n + 1 : n + 1 + self.horizon])
        across = self.residual_across_m * torch.tanh(raw[:, n + 1 + self.horizon :])
        return params, merge_rate, along, across
