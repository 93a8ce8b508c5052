"""The model's hyper-parameters in one typed place (a training config's `model:` section maps onto it)."""

from __future__ import annotations

from dataclasses import dataclass

DECODERS = ("latent", "car_following", "yielding")
LEADER_DECODERS = ("car_following", "yielding")  # decoders that see the agent in the way of each path
FOLLOWS = ("first", "binding", "queue")
LEADER_MOTIONS = ("constant", "predicted")
LONGITUDINALS = ("position", "acceleration")
YIELDING_CAPS = ("idm", "leader", "leader_until_clear")
YIELDING_RESUMES = ("jump", "accelerate")
# a choice field: (its values, the value that needs no particular decoder, the decoders any other value needs)
CHOICE_FIELDS = {
    "leader_motion": (LEADER_MOTIONS, "constant", LEADER_DECODERS),
    "longitudinal": (LONGITUDINALS, "position", ("car_following",)),
    "yielding_cap": (YIELDING_CAPS, "idm", ("yielding",)),
    "yielding_resume": (YIELDING_RESUMES, "jump", ("yielding",)),
    "follow": (FOLLOWS, None, ()),
}
# switches without weights that a fine-tune may turn on or off
RULE_FIELDS = (
    "silence_vehicles_behind",
    "vehicles_join_own_lanes",
    "silence_standing_vehicles_aside",
    "bridge_lane_gaps_m",
    "fill_lane_gaps",
    "bridge_lost_turns",
    "fill_lost_start",
)
DECODER_FIELDS = (
    "decoder",
    "follow",
    "leader_motion",
    "residual_along_m",
    "residual_across_m",
    "longitudinal",
    "residual_acceleration_mps2",
    "yielding_cap",
    "leader_spread",
    "leader_uncertainty",
    "stop_calibration",
    "yielding_resume",
    "leader_sees_walkers",
    "leader_sees_attribute",
    "leader_waits_for_walkers",
    "decoder_sees_leaders",
    "decoder_sees_controls",
)  # what a fine-tune with a fresh decoder may change


@dataclass(frozen=True)
class ModelConfig:
    """The model's hyper-parameters (a training config's `model:` section); invalid values raise ValueError."""

    hidden: int = 32  # encoder and aggregation size
    layers: int = 2  # heterogeneous attention layers
    residual: bool = False  # add each attention layer's input to its output (lanes and vehicles)
    path_attention: int = 128  # focal-to-path-nodes attention size
    path_heads: int = 4
    latent: int = 5  # z of the latent-variable decoder
    modes: int = 10  # K
    max_steps: int = 15  # lane nodes per sampled traversal
    samples_train: int = 200  # traversals sampled per agent in training
    samples_eval: int = 1000  # ... at inference
    kmeans_iterations: int = 15
    probabilities: str = "fraction"  # "fraction" of samples per cluster, or "rank" (the reference's 1/rank)
    decoder: str = "latent"  # "latent": the paper's MLP decoder; "car_following": IDM along each path;
    # "yielding": the paper's decoder slowed by IDM for the agent in the way (model/yielding_decoder.py)
    follow: str = "first"  # whom the IDM decoders brake for: "first" agent in the way of a path, or
    # "binding": the first and the one that leaves the least room at the horizon (model/in_the_way.py), or
    # "queue": those and the nearest vehicle standing beyond the first (the end of its queue, `queue_end`)
    leader_motion: str = "constant"  # the car-following and yielding decoders' leaders keep their speed
    # ("constant") or change it at an acceleration predicted from their encoding ("predicted", car_following.py)
    residual_along_m: float = 3.0  # the car-following decoder's bounded residuals, metres along and across
    residual_across_m: float = 2.0  # its path (a tanh scaled to +-this)
    longitudinal: str = "position"  # the car-following decoder's longitudinal residual: a distance along the
    # path ("position", +-residual_along_m) or an acceleration added to IDM's at each step ("acceleration")
    residual_acceleration_mps2: float = 2.0  # its bound with longitudinal: acceleration
    yielding_cap: str = "idm"  # how far the yielding decoder lets a mode get behind its leader: as far as an
    # IDM driver gets ("idm"), up to the leader's back less a margin ("leader", model/yielding_decoder.py),
    # the same with a pedestrian walking across holding it back only until it has left ("leader_until_clear")
    leader_spread: bool = False  # the yielding decoder's leaders change speed by the head's prediction plus a
    # per-sample part drawn from the latent: some modes see a queue's head drive off, others not
    leader_uncertainty: bool = False  # that part scaled by a head's per-leader standard deviation, which the
    # leader-motion loss holds to the known futures as a Gaussian likelihood (model/leader_motion_loss.py)
    yielding_resume: str = "jump"  # how the yielding decoder's held mode goes on once its leader has left:
    # back onto its own trajectory in one step ("jump"), or from the speed it was held at, gaining at most
    # the recorded drivers' 2.6 m/s^2 and never faster than its own steps ("accelerate", held_back)
    leader_sees_walkers: bool = False  # the leader-motion head also sees the nearest pedestrian walking
    # across the path beyond each leader (how far beyond it, when it clears the way): a car ahead that must
    # wait for a walker holds its queue back (`in_the_way.walker_beyond`, `car_following.WalkerAhead`)
    leader_sees_attribute: bool = False  # the yielding decoder's leader-motion head also reads each leader's
    # nuScenes attribute now (parked, stopped, moving; the graph's `attribute`): a parked car stays where a
    # queue's head drives off (`leader_attribute.LeaderAttribute`)
    leader_waits_for_walkers: bool = False  # the yielding decoder's vehicle leaders (caps "leader",
    # "leader_until_clear") stay behind the nearest pedestrian walking across the path beyond each until it
    # has cleared the way, then go on with their own motion from where they waited; the mode behind waits
    # with them (`yielding_decoder.waited_for_walkers`); a pedestrian walking across the straight run past
    # a path's last pose is in its way too, and where one leads a path the nearest vehicle beyond it is the
    # end of its queue at any speed (`in_the_way.WhoLeads`). A rule, no weights
    decoder_sees_leaders: bool = False  # the yielding decoder's trajectory network also sees each path's
    # first agent in the way (whether there is one, its gap, speed, predicted acceleration, whether it is a
    # pedestrian, the focal speed and offset) through a layer added to its per-path part, starting at nought
    # (`leader_context.LeaderContext`): removing the leader ahead changes an input of the trajectory itself
    decoder_sees_controls: bool = False  # ... and how far along each path the first stop line or traffic
    # light is (`path_geometry.PathPolylines.control_gap`), through a layer of its own starting at nought: a
    # car standing short of the line with nobody ahead will move up, one at the line may be held by the light
    silence_vehicles_behind: bool = False  # vehicles more than 5 m behind the focal car send no
    # vehicle-to-lane or vehicle-to-vehicle message (the graph keeps its edges; model/vehicle_messages.py).
    # A rule, no weights
    vehicles_join_own_lanes: bool = False  # a vehicle other than the focal car sends vehicle-to-lane
    # messages only to the lane nodes it is on (a pose within 2 m), not to every one within the graph's 10 m.
    # A rule, no weights
    silence_standing_vehicles_aside: bool = False  # a vehicle standing (under 0.5 m/s) on no lane node the
    # focal car can drive onto without changing lanes (its start nodes and their successors) sends no
    # vehicle-to-vehicle message: a car parked or queued one lane over reaches neither the focal car's nor
    # its leader's encoding; it still joins its own lane and the decoder's in-the-way search. A rule, no weights
    bridge_lane_gaps_m: float = 0.0  # a graph that lost lane nodes is repaired before the model reads it: a
    # node with no successor is joined to the node starting straight ahead of it within this many metres that
    # has no predecessor, and a focal agent on no lane node starts on the node heading its way nearest its
    # line of travel (`lane_gaps.bridge_lane_gaps`); a complete map rarely changes. 0: off. A rule, no weights
    bridge_lost_turns: bool = False  # with bridge_lane_gaps_m: a node with no successor inside the crop
    # (5 m from its edge) that no straight bridge joins turns onto the node a turn of up to 100 degrees
    # reaches within 30 m, even one with other predecessors: a junction connector lost. A rule, no weights
    fill_lane_gaps: bool = False  # with bridge_lane_gaps_m: each bridged gap is filled with lane nodes along
    # the curve between its two ends (no flags), in the Scene and the graph, before the model reads them
    # (`lane_gap_fill`); inference only, a training config that sets it is refused. A rule, no weights
    fill_lost_start: bool = False  # with fill_lane_gaps: a focal car on no lane node that fits it (none with
    # a pose within 3 m heading within 20 degrees of its own: its turning connector lost) gets one from where
    # it stands to the node a turn of up to 100 degrees from its pose reaches within 30 m, and may start on
    # it beside the labels' start nodes. A rule, no weights
    stop_calibration: bool = False  # a head gives each path's stopping samples the probability it predicts
    # of being stopped at 6 s; the modes' probabilities follow (model/stop_calibration.py)

    def __post_init__(self) -> None:
        problems = []
        for name in ("hidden", "path_attention", "path_heads", "latent", "modes", "max_steps"):
            if getattr(self, name) < 1:
                problems.append(f"{name} must be at least 1, found {getattr(self, name)}")
        if self.path_heads >= 1 and self.path_attention % self.path_heads:
            problems.append(
                f"path_attention ({self.path_attention}) must be a multiple of path_heads ({self.path_heads})"
            )
        for name in ("samples_train", "samples_eval"):
            if getattr(self, name) < self.modes:
                problems.append(
                    f"{name} ({getattr(self, name)}) must be at least modes ({self.modes}): k-means needs a sample per mode"
                )
        if self.probabilities not in ("fraction", "rank"):
            problems.append(f"probabilities must be 'fraction' or 'rank', found {self.probabilities!r}")
        if not 0.0 <= self.bridge_lane_gaps_m <= 100.0:
            problems.append(
                f"bridge_lane_gaps_m must be between 0 (off) and 100 m, found {self.bridge_lane_gaps_m}"
            )
        for name in ("fill_lane_gaps", "bridge_lost_turns"):
            if getattr(self, name) and not self.bridge_lane_gaps_m:
                problems.append(
                    f"{name} acts on the gaps bridge_lane_gaps_m finds: set bridge_lane_gaps_m too"
                )
        if self.fill_lost_start and not self.fill_lane_gaps:
            problems.append("fill_lost_start fills as fill_lane_gaps does: set fill_lane_gaps too")
        problems += self._decoder_problems()
        if problems:
            raise ValueError("; ".join(problems))

    def _decoder_problems(self) -> list[str]:
        problems = []
        if self.decoder not in DECODERS:
            problems.append(f"decoder must be one of {', '.join(DECODERS)}, found {self.decoder!r}")
        for name, (choices, plain, needs) in CHOICE_FIELDS.items():
            value = getattr(self, name)
            if value not in choices:
                problems.append(f"{name} must be one of {', '.join(choices)}, found {value!r}")
            elif needs and value != plain and self.decoder not in needs:
                problems.append(f"{name}: {value} needs decoder: {' or '.join(needs)}")
        for name in ("residual_along_m", "residual_across_m", "residual_acceleration_mps2"):
            if not getattr(self, name) > 0:
                problems.append(f"{name} must be above 0, found {getattr(self, name)}")
        return problems + self._leader_problems()

    def _leader_problems(self) -> list[str]:
        problems = []
        if self.leader_spread and (self.decoder != "yielding" or self.leader_motion != "predicted"):
            problems.append("leader_spread needs decoder: yielding and leader_motion: predicted")
        if self.leader_sees_walkers and self.leader_motion != "predicted":
            problems.append("leader_sees_walkers needs leader_motion: predicted")
        if self.leader_sees_attribute and (self.decoder != "yielding" or self.leader_motion != "predicted"):
            problems.append("leader_sees_attribute needs decoder: yielding and leader_motion: predicted")
        if self.leader_waits_for_walkers and (self.decoder != "yielding" or self.yielding_cap == "idm"):
            problems.append(
                "leader_waits_for_walkers needs decoder: yielding with yielding_cap: leader or leader_until_clear"
            )
        if self.decoder_sees_leaders and self.decoder != "yielding":
            problems.append("decoder_sees_leaders needs decoder: yielding")
        if self.decoder_sees_controls and not self.decoder_sees_leaders:
            problems.append("decoder_sees_controls needs decoder_sees_leaders: true")
        if self.leader_uncertainty and not self.leader_spread:
            problems.append("leader_uncertainty needs leader_spread: true")
        if self.stop_calibration and self.probabilities != "fraction":
            problems.append("stop_calibration needs probabilities: fraction (it re-weights the samples)")
        return problems
