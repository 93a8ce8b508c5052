"""What an explanation explains: a mode's trajectory (`best`, `mode:K`, `minade`) or a route's probability
(`route` or `route:LANE`: the log-probability of the most sampled traversal, through LANE if given - a policy
term, so that a change of route is explained, not only one mode's shape)."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from xhgp.explain.frozen import FrozenSample, Replicas


@dataclass(frozen=True)
class Target:
    """What an explanation explains: a mode's trajectory, or a route's edges (and its stop node) under the
    policy."""

    name: str
    mode: int  # the mode a trajectory target reads (the most probable one for a route target)
    route: torch.Tensor | None = None  # policy edge indices of a route target
    stop: int | None = None  # the lane node where a route target's traversal chose to stop

    @classmethod
    def parse(cls, name: str, frozen: FrozenSample) -> Target:
        """The target named `name` (best, mode:K, minade, route or route:LANE) on one frozen sample."""
        if name == "route" or name.startswith("route:"):
            edges, stop = frozen.route(name.split(":", 1)[1] if ":" in name else None)
            return cls(name, frozen.target_mode(name), edges, stop)
        return cls(name, frozen.target_mode(name))

    @property
    def is_route(self) -> bool:
        """Whether it explains a route of the policy rather than a trajectory."""
        return self.route is not None

    def replicate(self, frozen: FrozenSample, count: int) -> Replicas:
        """The copies one evaluation of this target needs (only the target mode's samples are decoded)."""
        return frozen.replicate(count, None if self.is_route else self.mode)

    def evaluate(
        self, frozen: FrozenSample, replicas: Replicas, edge_weight: dict | None = None
    ) -> torch.Tensor:
        """[R, 24] the target mode's trajectory (metres, agent frame, flattened), or [R, 1] the route's
        log-probability (its edges' and its stop's), per copy."""
        modes, edge_log_p, goal_log_p = frozen.forward(
            edge_weight, replicas, decode=not self.is_route, policy=self.is_route
        )
        if self.route is not None:
            log_p = edge_log_p[:, self.route].sum(1, keepdim=True)
            return log_p + goal_log_p[:, self.stop : self.stop + 1] if self.stop is not None else log_p
        return modes[:, 0 if replicas.mode is not None else self.mode].flatten(1)

    def distance(self, output: torch.Tensor, reference: torch.Tensor) -> torch.Tensor:
        """[R] how far an output is from a reference output: ADE in metres, or the absolute log-probability."""
        if self.route is not None:
            return (output - reference).abs().squeeze(1)
        return (output - reference).view(output.shape[0], -1, 2).norm(dim=-1).mean(-1)
